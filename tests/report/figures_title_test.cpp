// The figures' titles (scripts/figures.py, embedded in `tubempc run`) name the scenario once:
// the model's name comes first only when the scenario's name does not already hold it.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

namespace {

namespace fs = std::filesystem;

struct Tags {
  int status;
  std::string out;
};

// The title tag (make_model(...).tag) of figures.py for each "model scenario" pair, one a line.
Tags titleTags(const std::string& pairs) {
  const fs::path dir = fs::temp_directory_path() / "tubempc_figures_title_test";
  fs::create_directories(dir);
  std::ofstream(dir / "tags.py")
      << "import sys\n"
         "sys.path.insert(0, sys.argv[1])\n"
         "import figures\n"
         "args = sys.argv[2:]\n"
         "for model, scenario in zip(args[::2], args[1::2]):\n"
         "    summary = {'scenario': scenario, 'model': {'name': model}}\n"
         "    print(figures.make_model(summary, 2).tag)\n";
  const std::string cmd = "PYTHONDONTWRITEBYTECODE=1 /usr/bin/python3 " +
                          (dir / "tags.py").string() + " " + std::string(TUBEMPC_SOURCE_DIR) +
                          "/scripts " + pairs + " 2>/dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int st = pclose(p);
  fs::remove_all(dir);
  return {WEXITSTATUS(st), out};
}

TEST(FigureTitles, NameTheModelOnlyWhenTheScenarioDoesNot) {
  const Tags t =
      titleTags("pendulum pendulum quadrotor quadrotor-paper cstr hot-start quadtank quadtankish");
  if (t.status == 3) GTEST_SKIP() << "python3-matplotlib is not installed";
  ASSERT_EQ(t.status, 0) << t.out;
  EXPECT_EQ(t.out,
            "pendulum\n"                // was "pendulum, pendulum"
            "quadrotor-paper\n"         // the model is a word of the scenario's name
            "cstr, hot-start\n"         // it is not
            "quadtank, quadtankish\n")  // a longer word is another name
      << t.out;
}

}  // namespace
