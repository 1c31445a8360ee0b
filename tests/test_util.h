#pragma once
// Shared helpers for the test suites.
#include <gtest/gtest.h>

#include <string>

#include "pipeline/scene.h"

namespace hairref::test {

std::string sourceDir();
// ../shared/data/<name> beside the repository, or "" when it is not there.
std::string sharedData(const std::string& name);
// data/scenes/<name>.toml of this repository, its assets read from assetsDir.
Scene shippedScene(const std::string& name, const std::string& assetsDir);
// A fresh empty folder under the build tree for one test.
std::string tempDir(const std::string& name);
void writeFile(const std::string& path, const std::string& bytes);
std::string readFile(const std::string& path);
// Runs the hairref binary with arguments; returns the exit code and captures stderr+stdout.
int runCli(const std::string& args, std::string* output);

}  // namespace hairref::test

#define HAIRREF_REQUIRE_DATA(var, name)                                                      \
  const std::string var = ::hairref::test::sharedData(name);                               \
  if (var.empty()) GTEST_SKIP() << "../shared/data/" name " is not beside the repository"
