// `polytile view` under a virtual X display (Xvfb) on lavapipe with validation: presented
// frames match the headless render of the same view, the panel is drawn over them, and
// scripted rebuilds (new seed, finer cubes, naive tiles, resizing) land on what a fresh build
// of the same options renders.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "io/image_io.h"
#include "support/test_support.h"

extern char** environ;

namespace polytile {
namespace {

// An Xvfb server on the first free display (-displayfd: the server picks it and writes its
// number back, so tests running at once never race for one), stopped on destruction.
class VirtualDisplay {
 public:
  VirtualDisplay() {
    int fds[2];
    if (::pipe(fds) != 0) return;
    const std::string fd = std::to_string(fds[1]);
    const char* argv[] = {"Xvfb",         "-displayfd", fd.c_str(), "-screen",  "0",
                          "1920x1080x24", "-nolisten",  "tcp",      "-noreset", nullptr};
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    const int spawned =
        posix_spawnp(&pid_, "Xvfb", &actions, nullptr, const_cast<char**>(argv), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(fds[1]);
    if (spawned != 0) {
      pid_ = -1;
      ::close(fds[0]);
      return;
    }
    char buffer[32] = {};
    size_t length = 0;
    while (length + 1 < sizeof(buffer)) {
      const ssize_t got = ::read(fds[0], buffer + length, 1);
      if (got <= 0 || buffer[length] == '\n') break;
      ++length;
    }
    ::close(fds[0]);
    if (length > 0) display_ = std::string(":").append(buffer, length);
  }
  ~VirtualDisplay() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  VirtualDisplay(const VirtualDisplay&) = delete;
  VirtualDisplay& operator=(const VirtualDisplay&) = delete;

  // ":N", or empty when Xvfb could not start.
  const std::string& display() const { return display_; }

 private:
  pid_t pid_ = -1;
  std::string display_;
};

struct Difference {
  double mean = 0;        // mean |a - b| over the bytes, /255 units
  double within_two = 0;  // fraction of bytes that differ by at most 2
};

// Over the pixels of [x0, x1) x [y0, y1) (RGB only).
Difference compare(const Image& a, const Image& b, int x0 = 0, int y0 = 0, int x1 = -1,
                   int y1 = -1) {
  if (x1 < 0) x1 = a.width;
  if (y1 < 0) y1 = a.height;
  Difference difference;
  double sum = 0, close = 0, count = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x)
      for (int c = 0; c < 3; ++c) {
        const size_t i = (size_t(y) * size_t(a.width) + size_t(x)) * 4 + size_t(c);
        const int d = std::abs(int(a.rgba[i]) - int(b.rgba[i]));
        sum += d;
        close += d <= 2;
        count += 1;
      }
  difference.mean = sum / count;
  difference.within_two = close / count;
  return difference;
}

class ViewerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    display_ = new VirtualDisplay();
    dir_ = new std::filesystem::path();
    mesh_ = test::sharedAsset("meshes/spot.obj").string();
    texture_ = test::sharedAsset("textures/gimp-stone33.png").string();
  }
  static void TearDownTestSuite() {
    delete display_;
    delete dir_;
  }
  void SetUp() override {
    ASSERT_FALSE(display_->display().empty()) << "Xvfb (package xvfb) did not start";
    // A folder per test: ctest runs the tests of this file as processes side by side.
    *dir_ = test::scratchDir(std::string("viewer_") +
                             ::testing::UnitTest::GetInstance()->current_test_info()->name());
  }

  // `polytile build` of spot with the options every test shares, plus `extra`.
  static std::string build(const std::string& name, const std::string& extra,
                           const std::string& texture = texture_) {
    const std::string path = (*dir_ / (name + ".ptl")).string();
    if (!std::filesystem::exists(path)) {
      const test::CliResult result =
          test::runCli("build --mesh " + mesh_ + " --texture " + texture +
                       " --tile-size 32 --synthesis quilt --cpu " + extra + " -o " + path);
      EXPECT_EQ(result.exit_code, 0) << result.output;
    }
    return path;
  }
  static test::CliResult view(const std::string& arguments) {
    return test::runCli(
        "view --mesh " + mesh_ + " --texture " + texture_ + " --no-vsync " + arguments,
        "DISPLAY=" + display_->display());
  }
  static Image render(const std::string& asset, const std::string& arguments) {
    const std::string out = (*dir_ / "headless.png").string();
    const test::CliResult result =
        test::runCli("render --mesh " + mesh_ + " --texture " + texture_ + " --asset " + asset +
                     " " + arguments + " -o " + out);
    EXPECT_EQ(result.exit_code, 0) << result.output;
    return loadImage(out);
  }
  static void expectClean(const test::CliResult& result) {
    EXPECT_EQ(result.exit_code, 0) << result.output;
    EXPECT_EQ(result.output.find("Vulkan validation"), std::string::npos) << result.output;
  }
  // The scripted view of `asset` at 480x270 against the headless render of `expected`.
  static void expectScriptLandsOn(const std::string& asset, const std::string& script,
                                  const std::string& expected,
                                  const std::string& render_arguments = "") {
    const std::string shot = (*dir_ / "scripted.png").string();
    const test::CliResult result =
        view("--asset " + asset + " --width 480 --height 270 --no-panel --frames 3 " +
             "--script '" + script + "' --screenshot " + shot);
    expectClean(result);
    const Image presented = loadImage(shot);
    const Image headless = render(expected, "--width 480 --height 270 " + render_arguments);
    ASSERT_EQ(presented.width, headless.width);
    ASSERT_EQ(presented.height, headless.height);
    const Difference d = compare(presented, headless);
    EXPECT_LT(d.mean, 0.5) << script;
    EXPECT_GT(d.within_two, 0.999) << script;
  }

  static VirtualDisplay* display_;
  static std::filesystem::path* dir_;
  static std::string mesh_, texture_;
};
VirtualDisplay* ViewerTest::display_ = nullptr;
std::filesystem::path* ViewerTest::dir_ = nullptr;
std::string ViewerTest::mesh_, ViewerTest::texture_;

TEST_F(ViewerTest, PresentsThirtyFramesOfSpotAt720pMatchingTheHeadlessRender) {
  const std::string asset = build("seed1", "--resolution 20 --seed 1");
  const std::string shot = (*dir_ / "view.png").string(), stats = (*dir_ / "view.json").string();
  const test::CliResult result =
      view("--asset " + asset + " --width 1280 --height 720 --no-panel --frames 30 --screenshot " +
           shot + " --stats " + stats);
  expectClean(result);
  const nlohmann::json json = nlohmann::json::parse(std::ifstream(stats));
  EXPECT_GE(json["frames_presented"].get<int>(), 30);
  std::printf(
      "viewer %.2f ms per presented frame (scene %.2f ms on the GPU); headless %.2f ms per "
      "frame (%.2f ms on the GPU), spot 1280x720 on %s\n",
      json["viewer_frame_ms_median"].get<double>(), json["viewer_gpu_ms_median"].get<double>(),
      json["headless_frame_ms_median"].get<double>(), json["headless_gpu_ms_median"].get<double>(),
      json["device"].get<std::string>().c_str());

  const Image presented = loadImage(shot);
  const Image headless = render(asset, "--width 1280 --height 720");
  ASSERT_EQ(presented.width, 1280);
  ASSERT_EQ(presented.height, 720);
  const Difference d = compare(presented, headless);
  EXPECT_LT(d.mean, 0.5);
  EXPECT_GT(d.within_two, 0.999);
}

TEST_F(ViewerTest, DrawsThePanelOverTheScene) {
  const std::string asset = build("seed1", "--resolution 20 --seed 1");
  const std::string shot = (*dir_ / "panel.png").string();
  expectClean(
      view("--asset " + asset + " --width 640 --height 360 --frames 3 --screenshot " + shot));
  const Image presented = loadImage(shot);
  const Image headless = render(asset, "--width 640 --height 360");
  EXPECT_GT(compare(presented, headless, 0, 0, 200, 100).mean, 10.0) << "no panel at the top left";
  EXPECT_LT(compare(presented, headless, 400, 0).mean, 0.5) << "the scene beside the panel";
}

TEST_F(ViewerTest, NewSeedRebuildsTheTilesOnTheSamePolycube) {
  expectScriptLandsOn(build("seed1", "--resolution 20 --seed 1"), "R",
                      build("seed2", "--resolution 20 --seed 2"));
}

TEST_F(ViewerTest, FinerCubesRebuildEverything) {
  // ] makes the cubes 1.25x finer: resolution 20 -> 25.
  expectScriptLandsOn(build("seed1", "--resolution 20 --seed 1"), "]",
                      build("res25", "--resolution 25 --seed 1"));
}

// --optimize full at 40 cubes maps spot subdivided (edges of 0.5 cubes to 0.3): the viewer draws
// the subdivision, and a tile rebuild keeps it and its coordinates.
TEST_F(ViewerTest, ASubdividedAssetKeepsItsSubdivisionThroughARebuild) {
  expectScriptLandsOn(build("full1", "--resolution 40 --seed 1 --optimize full"), "R",
                      build("full2", "--resolution 40 --seed 2 --optimize full"));
}

TEST_F(ViewerTest, NaiveTilesAreBuiltOffTheRenderThread) {
  expectScriptLandsOn(build("seed1", "--resolution 20 --seed 1"), "3",
                      build("seed1", "--resolution 20 --seed 1"), "--shader naive");
}

TEST_F(ViewerTest, NextTextureKeyRetilesFromTheNextImageInItsFolder) {
  // The shared textures sorted: ..., gimp-stone33.png, gimp-walnut.png, ...
  const std::string walnut = test::sharedAsset("textures/gimp-walnut.png").string();
  expectScriptLandsOn(build("seed1", "--resolution 20 --seed 1"), "N",
                      build("walnut", "--resolution 20 --seed 1", walnut));
}

TEST_F(ViewerTest, FollowsAResizedWindowAndShaderKeys) {
  const std::string asset = build("seed1", "--resolution 20 --seed 1");
  const std::string shot = (*dir_ / "resized.png").string();
  expectClean(view("--asset " + asset +
                   " --width 480 --height 270 --no-panel --frames 3 --script 'resize:320x200,5'"
                   " --screenshot " +
                   shot));
  const Image presented = loadImage(shot);
  ASSERT_EQ(presented.width, 320);
  ASSERT_EQ(presented.height, 200);
  const Image headless = render(asset, "--width 320 --height 200 --shader cells");
  const Difference d = compare(presented, headless);
  EXPECT_LT(d.mean, 0.5);
  EXPECT_GT(d.within_two, 0.999);
}

TEST_F(ViewerTest, WithoutATextureTheTexturedShadersFallBackToPolytile) {
  // An asset alone: triplanar and naive need the texture, so the view shows polytile (and a
  // script that asks for naive tiles does not wait for them).
  const std::string asset = build("seed1", "--resolution 20 --seed 1");
  const std::string shot = (*dir_ / "untextured.png").string();
  const test::CliResult result =
      test::runCli("view --mesh " + mesh_ + " --asset " + asset +
                       " --no-vsync --no-panel --width 480 --height 270 " +
                       "--frames 3 --shader naive --script 'R,2' --screenshot " + shot,
                   "DISPLAY=" + display_->display());
  expectClean(result);
  const Difference d = compare(loadImage(shot), render(asset, "--width 480 --height 270"));
  EXPECT_LT(d.mean, 0.5);
  EXPECT_GT(d.within_two, 0.999);
}

TEST_F(ViewerTest, BadInputsGetOneLineErrors) {
  const std::string asset = build("seed1", "--resolution 20 --seed 1");
  test::CliResult result =
      test::runCli("view --mesh " + mesh_ + " --asset " + asset + " --frames 1", "-u DISPLAY");
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find("cannot open a window"), std::string::npos) << result.output;
  result = view("--asset " + asset + " --frames 1 --script 'R,Z'");
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find("script token 'Z'"), std::string::npos) << result.output;
  result = view("--frames 1 --asset " + asset + " --stats /nonexistent-dir/x.json");
  EXPECT_EQ(result.exit_code, 1) << result.output;
  result = test::runCli("view --mesh " + mesh_ + " --frames 1", "DISPLAY=" + display_->display());
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find("needs --asset, or --texture"), std::string::npos) << result.output;
}

}  // namespace
}  // namespace polytile
