// The CMake package: install to a prefix, configure and build a consumer with
// find_package(hairref), run it. Slow (a configure and two builds): label 'slow'.
#include <gtest/gtest.h>

#include <cstdlib>

#include "test_util.h"

TEST(InstallSlow, FindPackageConsumerBuildsAndRuns) {
  std::string dir = hairref::test::tempDir("install");
  std::string bin = std::string(HAIRREF_BINARY_PATH);
  std::string build = bin.substr(0, bin.rfind('/'));
  std::string cmd = "cmake --install " + build + " --prefix " + dir + "/prefix > " + dir + "/install.log 2>&1 && cmake -S " +
                    hairref::test::sourceDir() + "/tests/consumer -B " + dir + "/consumer -DCMAKE_PREFIX_PATH=" + dir +
                    "/prefix > " + dir + "/configure.log 2>&1 && cmake --build " + dir + "/consumer -j 2 > " + dir +
                    "/build.log 2>&1 && " + dir + "/consumer/consumer > " + dir + "/run.log 2>&1";
  int rc = std::system(cmd.c_str());
  EXPECT_EQ(rc, 0) << "see " << dir << "/*.log";
  EXPECT_NE(hairref::test::readFile(dir + "/run.log").find("consumer: pass"), std::string::npos);
}
