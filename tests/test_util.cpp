#include "test_util.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

namespace hairref::test {

std::string sourceDir() { return HAIRREF_SOURCE_DIR; }

std::string sharedData(const std::string& name) {
  fs::path p = fs::path(HAIRREF_SOURCE_DIR).parent_path() / "shared" / "data" / name;
  return fs::is_directory(p) ? p.string() : std::string();
}

Scene shippedScene(const std::string& name, const std::string& assetsDir) {
  SceneOverrides ov;
  ov.assetsDir = assetsDir;
  return loadScene(sourceDir() + "/data/scenes/" + name + ".toml", ov);
}

namespace {
// The process's scratch folder, removed when the test process ends (set
// HAIRREF_KEEP_TEST_FILES to keep it for a look): a CI run would otherwise leave gigabytes.
struct TempRoot {
  fs::path path = fs::temp_directory_path() / ("hairref_test_" + std::to_string(::getpid()));
  ~TempRoot() {
    std::error_code ec;
    if (!std::getenv("HAIRREF_KEEP_TEST_FILES")) fs::remove_all(path, ec);
  }
};
}  // namespace

std::string tempDir(const std::string& name) {
  static TempRoot root;
  fs::path p = root.path / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

void writeFile(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary);
  f << bytes;
}

std::string readFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

int runCli(const std::string& args, std::string* output) {
  std::string cmd = std::string(HAIRREF_BINARY_PATH) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  std::string out;
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  int st = pclose(p);
  if (output) *output = out;
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

}  // namespace hairref::test
