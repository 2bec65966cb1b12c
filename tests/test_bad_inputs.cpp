// Hostile and broken input, end to end: every file of the bad-input corpus (tests/data/bad/,
// listed with its expected message in manifest.tsv) fails with exit code 1 and one line on
// stderr, never a crash and never an output file; SIGINT/SIGTERM leave no partial output; and a
// machine without any Vulkan driver gets a clear message instead of a hang.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "asset/asset.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "io/image_io.h"
#include "io/mesh_io.h"
#include "support/test_support.h"

extern char** environ;

namespace polytile {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

const fs::path kBadDir = fs::path(POLYTILE_SOURCE_DIR) / "tests/data/bad";

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// ---------------------------------------------------------------------------------------------
// Running the CLI as a child process, stdout and stderr kept apart.

struct Finished {
  int exit_code = -1;  // when it exited
  int signal = 0;      // when a signal ended it
  bool timed_out = false;
  std::string out, err;
};

struct Child {
  pid_t pid = -1;
  fs::path out_file, err_file;
};

// Starts POLYTILE_CLI with `arguments`, stdin from /dev/null and stdout/stderr into files in
// `dir`. `environment` entries "NAME=value" set a variable, "NAME" removes it.
Child startCli(const std::vector<std::string>& arguments, const fs::path& dir,
               const std::vector<std::string>& environment = {}) {
  Child child;
  child.out_file = dir / "cli.stdout";
  child.err_file = dir / "cli.stderr";
  std::vector<std::string> env;
  for (char** entry = environ; *entry != nullptr; ++entry) {
    const std::string text = *entry;
    const std::string name = text.substr(0, text.find('='));
    bool replaced = false;
    for (const std::string& change : environment)
      replaced |= change.substr(0, change.find('=')) == name;
    if (!replaced) env.push_back(text);
  }
  for (const std::string& change : environment)
    if (change.find('=') != std::string::npos) env.push_back(change);
  std::vector<std::string> argv_text = {POLYTILE_CLI};
  argv_text.insert(argv_text.end(), arguments.begin(), arguments.end());
  std::vector<char*> argv, envp;
  for (std::string& text : argv_text) argv.push_back(text.data());
  for (std::string& text : env) envp.push_back(text.data());
  argv.push_back(nullptr);
  envp.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, child.out_file.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, child.err_file.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (posix_spawn(&child.pid, argv[0], &actions, nullptr, argv.data(), envp.data()) != 0)
    child.pid = -1;
  posix_spawn_file_actions_destroy(&actions);
  return child;
}

// Whether the child has exited (reaping it into `status`).
bool hasExited(const Child& child, int* status) {
  return ::waitpid(child.pid, status, WNOHANG) == child.pid;
}

Finished finish(const Child& child, std::chrono::seconds timeout = 120s) {
  Finished result;
  int status = 0;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!hasExited(child, &status)) {
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(child.pid, SIGKILL);
      ::waitpid(child.pid, &status, 0);
      result.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(5ms);
  }
  if (WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) result.signal = WTERMSIG(status);
  result.out = readText(child.out_file);
  result.err = readText(child.err_file);
  return result;
}

Finished runCli(const std::vector<std::string>& arguments, const fs::path& dir,
                const std::vector<std::string>& environment = {}) {
  const Child child = startCli(arguments, dir, environment);
  if (child.pid < 0) {
    ADD_FAILURE() << "cannot start " << POLYTILE_CLI;
    return {};
  }
  return finish(child);
}

size_t lineCount(const std::string& text) {
  return size_t(std::count(text.begin(), text.end(), '\n'));
}

// Names of the "*.tmp-<pid>" files in `dir`.
std::vector<std::string> temporaries(const fs::path& dir) {
  std::vector<std::string> found;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.find(".tmp-") != std::string::npos) found.push_back(name);
  }
  return found;
}

// A failure the user can act on: exit code 1, one line "polytile: error: ..." containing
// `expected`, nothing on stdout, no signal, no hang.
void expectOneLineError(const Finished& run, const std::string& expected) {
  EXPECT_FALSE(run.timed_out);
  EXPECT_EQ(run.signal, 0) << "killed by signal " << run.signal << "\n" << run.err;
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_EQ(run.err.rfind("polytile: error: ", 0), 0u) << run.err;
  EXPECT_NE(run.err.find(expected), std::string::npos) << "expected '" << expected << "' in\n"
                                                       << run.err;
  EXPECT_EQ(lineCount(run.err), 1u) << run.err;
  EXPECT_EQ(run.out, "");
}

// ---------------------------------------------------------------------------------------------
// The corpus

struct BadFile {
  std::string file;
  std::string kind;  // mesh, texture or asset
  std::string expected;
};

// gtest names a failing parameter by this, not by a byte dump.
void PrintTo(const BadFile& entry, std::ostream* out) {
  *out << entry.file;
}

std::vector<BadFile> readManifest() {
  std::vector<BadFile> entries;
  std::ifstream in(kBadDir / "manifest.tsv");
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    BadFile entry;
    std::getline(fields, entry.file, '\t');
    std::getline(fields, entry.kind, '\t');
    std::getline(fields, entry.expected);
    entries.push_back(entry);
  }
  return entries;
}

TEST(BadInputCorpus, ManifestListsEveryFileAndEveryLoader) {
  const std::vector<BadFile> entries = readManifest();
  EXPECT_GE(entries.size(), 40u);
  std::set<std::string> listed, kinds, extensions;
  for (const BadFile& entry : entries) {
    EXPECT_TRUE(listed.insert(entry.file).second) << "listed twice: " << entry.file;
    EXPECT_TRUE(fs::is_regular_file(kBadDir / entry.file)) << entry.file;
    EXPECT_LE(fs::file_size(kBadDir / entry.file), 8192u) << entry.file << " is not small";
    EXPECT_FALSE(entry.expected.empty()) << entry.file;
    kinds.insert(entry.kind);
    extensions.insert(fs::path(entry.file).extension().string());
  }
  EXPECT_EQ(kinds, (std::set<std::string>{"asset", "mesh", "texture"}));
  for (const char* extension : {".obj", ".gltf", ".glb", ".png", ".jpg", ".bmp", ".tga", ".ptl"})
    EXPECT_TRUE(extensions.count(extension)) << "no bad " << extension << " file";
  for (const auto& file : fs::directory_iterator(kBadDir)) {
    const std::string name = file.path().filename().string();
    if (name != "manifest.tsv" && name != "README.md") {
      EXPECT_TRUE(listed.count(name)) << name << " is not in manifest.tsv";
    }
  }
}

class BadInput : public ::testing::TestWithParam<BadFile> {};

TEST_P(BadInput, FailsWithOneLineAndNoOutput) {
  const BadFile& entry = GetParam();
  const fs::path input = kBadDir / entry.file;
  const fs::path dir = test::scratchDir("bad_input_" + entry.file);
  if (entry.kind == "asset") {
    // No command reads assets yet: the library call the renderer will make.
    try {
      loadAsset(input);
      ADD_FAILURE() << entry.file << " loaded";
    } catch (const Error& error) {
      const std::string message = error.what();
      EXPECT_NE(message.find(entry.expected), std::string::npos) << message;
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    }
    return;
  }
  ASSERT_TRUE(entry.kind == "mesh" || entry.kind == "texture") << entry.kind;
  const fs::path output = dir / (entry.kind == "mesh" ? "out.obj" : "out.ptl");
  const fs::path stats = dir / "out.json";
  std::vector<std::string> arguments;
  if (entry.kind == "mesh")
    arguments = {"polycube", "--mesh", input.string(), "-o", output.string()};
  else
    arguments = {"build",     "--mesh",       test::sharedAsset("meshes/sphere.obj").string(),
                 "--texture", input.string(), "--resolution",
                 "8",         "-o",           output.string()};
  arguments.insert(arguments.end(), {"--stats", stats.string()});
  const Finished run = runCli(arguments, dir);
  expectOneLineError(run, entry.expected);
  EXPECT_FALSE(fs::exists(output));
  EXPECT_FALSE(fs::exists(stats));
  EXPECT_EQ(temporaries(dir), std::vector<std::string>{});
}

std::string testName(const ::testing::TestParamInfo<BadFile>& info) {
  std::string name = info.param.file;
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return name;
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadInput, ::testing::ValuesIn(readManifest()), testName);

// A symlink inside the model's folder that points outside it is as bad as "../" in the URI.
TEST(BadInputCorpus, GltfBufferSymlinkOutOfTheFolderIsRefused) {
  const fs::path dir = test::scratchDir("bad_input_symlink");
  fs::create_directories(dir / "model");
  {
    // The triangle triangle_external.gltf describes: three float3 positions, uint16 indices.
    const float positions[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint16_t indices[3] = {0, 1, 2};
    std::ofstream buffer(dir / "outside.bin", std::ios::binary);
    buffer.write(reinterpret_cast<const char*>(positions), sizeof positions);
    buffer.write(reinterpret_cast<const char*>(indices), sizeof indices);
  }
  fs::create_symlink(dir / "outside.bin", dir / "model" / "buffer.bin");
  std::string gltf =
      readText(fs::path(POLYTILE_SOURCE_DIR) / "tests/fuzz/corpus/gltf/triangle_external.gltf");
  std::ofstream(dir / "model" / "model.gltf") << gltf;
  try {
    loadMesh(dir / "model" / "model.gltf");
    ADD_FAILURE() << "a buffer outside the model's folder was read";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("outside the model's folder"), std::string::npos)
        << error.what();
  }
  // The same file read through a real file inside the folder loads.
  fs::remove(dir / "model" / "buffer.bin");
  fs::copy_file(dir / "outside.bin", dir / "model" / "buffer.bin");
  EXPECT_NO_THROW(loadMesh(dir / "model" / "model.gltf"));
}

// Found while building the fuzz seeds: stb reports a top-down BMP (negative height in its
// header, a valid file) with that negative height.
TEST(BadInputCorpus, TopDownBmpLoads) {
  const Image image =
      loadImage(fs::path(POLYTILE_SOURCE_DIR) / "tests/fuzz/corpus/image/bgra_2x2_top_down.bmp");
  EXPECT_EQ(image.width, 2);
  EXPECT_EQ(image.height, 2);
}

// ---------------------------------------------------------------------------------------------
// Interrupts

const std::string kPrevious = "the previous output, which an interrupted run must keep\n";

// `polytile build` of spot with 128-texel tiles: seconds of work, then a 30-40 MB asset.
std::vector<std::string> spotBuild(const fs::path& dir, const std::string& resolution,
                                   const std::string& synthesis) {
  return {"build",
          "--mesh",
          test::sharedAsset("meshes/spot.obj").string(),
          "--texture",
          test::sharedAsset("textures/unsplash-water.jpg").string(),
          "--resolution",
          resolution,
          "--tile-size",
          "128",
          "--synthesis",
          synthesis,
          "-o",
          (dir / "spot.ptl").string(),
          "--stats",
          (dir / "spot.json").string()};
}

// Exit 128 + signal with the one-line message, no temporary left, and the previous output
// intact; or, when `may_have_finished` (the signal may land just after the rename), a
// complete new asset in its place: never a partial one.
void expectInterrupted(const Finished& run, int signal_number, const fs::path& dir,
                       bool may_have_finished = false) {
  EXPECT_FALSE(run.timed_out);
  EXPECT_EQ(run.signal, 0) << "the signal killed it without clean-up";
  EXPECT_EQ(run.exit_code, 128 + signal_number) << run.err;
  const std::string name = signal_number == SIGINT ? "SIGINT" : "SIGTERM";
  EXPECT_EQ(run.err, "polytile: interrupted by " + name + "; unfinished outputs were removed\n");
  EXPECT_EQ(temporaries(dir), std::vector<std::string>{});
  if (may_have_finished && readText(dir / "spot.ptl") != kPrevious) {
    EXPECT_NO_THROW(loadAsset(dir / "spot.ptl"));
    return;
  }
  EXPECT_EQ(readText(dir / "spot.ptl"), kPrevious);
  EXPECT_FALSE(fs::exists(dir / "spot.json"));
}

TEST(Interrupt, SigtermMidwayKeepsThePreviousOutput) {
  const fs::path dir = test::scratchDir("interrupt_midway");
  std::ofstream(dir / "spot.ptl", std::ios::binary) << kPrevious;
  const Child child = startCli(spotBuild(dir, "96", "graphcut"), dir);
  ASSERT_GT(child.pid, 0);
  std::this_thread::sleep_for(500ms);
  int status = 0;
  ASSERT_FALSE(hasExited(child, &status)) << "the build ended within 0.5 s: make it larger";
  ::kill(child.pid, SIGTERM);
  expectInterrupted(finish(child, 60s), SIGTERM, dir);
}

// The signal lands while the asset is being written: its temporary must go too. The write
// lasts a few milliseconds, and on a loaded machine (the sanitizer suite, two tests at once)
// the poll below can miss it; a build that ends before its temporary is seen is run again, up
// to kWriteAttempts times.
TEST(Interrupt, SigintDuringTheWriteRemovesTheTemporary) {
  constexpr int kWriteAttempts = 5;
  const fs::path dir = test::scratchDir("interrupt_writing");
  for (int attempt = 1; attempt <= kWriteAttempts; ++attempt) {
    std::ofstream(dir / "spot.ptl", std::ios::binary | std::ios::trunc) << kPrevious;
    fs::remove(dir / "spot.json");
    const Child child = startCli(spotBuild(dir, "32", "quilt"), dir);
    ASSERT_GT(child.pid, 0);
    const fs::path temporary = dir / ("spot.ptl.tmp-" + std::to_string(child.pid));
    int status = 0;
    bool exited = false;
    while (!fs::exists(temporary) && !(exited = hasExited(child, &status)))
      std::this_thread::sleep_for(100us);
    if (exited) {
      // Missed: it must still have ended cleanly, with a complete asset and no temporary.
      ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << readText(child.err_file);
      EXPECT_EQ(temporaries(dir), std::vector<std::string>{});
      EXPECT_NO_THROW(loadAsset(dir / "spot.ptl"));
      continue;
    }
    ::kill(child.pid, SIGINT);
    expectInterrupted(finish(child, 60s), SIGINT, dir, /*may_have_finished=*/true);
    return;
  }
  FAIL() << "in " << kWriteAttempts << " builds none was seen writing its temporary";
}

// The same inside one process, deterministically: the signal arrives from inside the write.
TEST(Interrupt, WriteFileAtomicallyRemovesItsTemporaryOnSigterm) {
  const fs::path dir = test::scratchDir("interrupt_atomic_write");
  const fs::path path = dir / "out.bin", err = dir / "child.stderr";
  std::ofstream(path, std::ios::binary) << kPrevious;
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    // The child: no gtest assertions, and _exit on every path.
    FILE* stderr_file = std::fopen(err.c_str(), "w");
    if (stderr_file == nullptr) ::_exit(100);
    ::dup2(::fileno(stderr_file), STDERR_FILENO);
    installInterruptHandling("child");
    writeFileAtomically(path, [](std::ostream& stream) {
      stream << "half of a new file";
      stream.flush();
      ::kill(::getpid(), SIGTERM);
      for (;;) ::pause();  // the watcher thread ends the process
    });
    ::_exit(101);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 143);
  EXPECT_EQ(readText(err), "child: interrupted by SIGTERM; unfinished outputs were removed\n");
  EXPECT_EQ(readText(path), kPrevious);
  EXPECT_EQ(temporaries(dir), std::vector<std::string>{});
}

// Without installInterruptHandling (as here) writes behave as before, failed ones included.
TEST(Interrupt, WritesWorkWithoutTheHandler) {
  const fs::path dir = test::scratchDir("interrupt_registry");
  writeFileAtomically(dir / "a.txt", std::string_view("a"));
  EXPECT_THROW(writeFileAtomically(dir / "missing" / "b.txt", std::string_view("b")), Error);
  EXPECT_EQ(readText(dir / "a.txt"), "a");
  EXPECT_EQ(temporaries(dir), std::vector<std::string>{});
}

// ---------------------------------------------------------------------------------------------
// Vulkan

// No driver at all: a loader with no ICD to load. Validation off, as for a user (with it on,
// the loader's own complaints come through the debug messenger as extra lines; checked below).
const std::vector<std::string> kNoVulkanDriver = {"VK_DRIVER_FILES=/nonexistent.json",
                                                  "VK_ICD_FILENAMES", "VK_ADD_DRIVER_FILES",
                                                  "POLYTILE_VALIDATION"};

TEST(Vulkan, NoDeviceFailsWithAClearMessage) {
  const fs::path dir = test::scratchDir("no_vulkan_device");
  const std::string mesh = test::sharedAsset("meshes/sphere.obj").string();
  const std::vector<std::string> polycube = {
      "polycube", "--mesh", mesh, "--resolution", "8", "-o", (dir / "out.obj").string()};
  expectOneLineError(runCli(polycube, dir, kNoVulkanDriver), "no Vulkan device");
  EXPECT_FALSE(fs::exists(dir / "out.obj"));

  const Finished build = runCli(
      {"build", "--mesh", mesh, "--texture", test::sharedAsset("textures/gimp-brick.png").string(),
       "--resolution", "8", "-o", (dir / "out.ptl").string()},
      dir, kNoVulkanDriver);
  expectOneLineError(build, "no Vulkan device");
  EXPECT_FALSE(fs::exists(dir / "out.ptl"));

  // With validation requested: the same failure, the reason on the last line.
  std::vector<std::string> validated = kNoVulkanDriver;
  validated.back() = "POLYTILE_VALIDATION=1";
  const Finished checked = runCli(polycube, dir, validated);
  EXPECT_FALSE(checked.timed_out);
  EXPECT_EQ(checked.exit_code, 1) << checked.err;
  const size_t last_line = checked.err.rfind('\n', checked.err.size() - 2);
  EXPECT_EQ(checked.err.substr(last_line == std::string::npos ? 0 : last_line + 1),
            "polytile: error: no Vulkan device found; install mesa-vulkan-drivers for lavapipe\n");
  EXPECT_FALSE(fs::exists(dir / "out.obj"));

  // The CPU voxelizer needs no device.
  const Finished cpu = runCli(
      {"polycube", "--mesh", mesh, "--resolution", "8", "--cpu", "-o", (dir / "cpu.obj").string()},
      dir, kNoVulkanDriver);
  EXPECT_EQ(cpu.exit_code, 0) << cpu.err;
  EXPECT_TRUE(fs::exists(dir / "cpu.obj"));
}

}  // namespace
}  // namespace polytile
