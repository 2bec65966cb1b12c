#pragma once
// `polytile view`: the real-time preview. A window showing the mesh in any of polytile's
// shaders, orbit / pan / zoom, rebuilds off the render thread, screenshots, and a panel of
// stats (Dear ImGui when the build has it, else the window title). Scriptable for tests and
// benchmarks: `frames` presented frames, the last one written to `screenshot_path`.
#include <optional>
#include <string>
#include <vector>

#include "asset/asset.h"
#include "core/mesh.h"
#include "io/image_io.h"
#include "pipeline/build_pipeline.h"
#include "pipeline/render_pipeline.h"
#include "render/render.h"

namespace polytile {

struct ViewerInput {
  Mesh mesh;
  Image texture;             // may be empty with an asset (no triplanar / naive / rebuilds)
  std::string texture_path;  // its file: the next-texture key walks its folder
  std::optional<PolytileAsset> asset;  // else built from the texture with `build`
  BuildOptions build;                  // of the first build (ignored with an asset)
};

struct ViewerOptions {
  int width = 1280, height = 720;  // window framebuffer pixels
  RenderShader shader = RenderShader::Polytile;
  Camera camera;
  int msaa = 1;
  bool lit = true;
  bool panel = true;            // the stats panel (toggled with H)
  bool vsync = true;            // false: an immediate or mailbox present mode when there is one
  int frames = 0;               // > 0: present this many frames, then exit
  std::string screenshot_path;  // with frames: the last presented frame as PNG; else where
                                // the screenshot key writes (default polytile_NNN.png)
  std::string stats_path;       // with frames: frame times (viewer and headless) as JSON
  // Scripted input, one token per frame from the first (the next one once no rebuild is
  // running): a key of viewerControls() ("R", "]", "3", ...) or "resize:WxH". With frames,
  // the run goes on past `frames` until the script is done and its rebuilds have landed.
  std::vector<std::string> script;
  std::string device;  // Vulkan device name part
  std::string title;   // window title prefix (the mesh's file name)
};

// Opens the window and runs until it is closed (or `frames` are presented). Throws
// polytile::Error when there is no display, no Vulkan presentation, or bad input.
void runViewer(ViewerInput input, const ViewerOptions& options);

// The key and mouse bindings, one per line (for --help and the panel).
const char* viewerControls();

// Throws polytile::Error naming a script token that is neither a bound key nor resize:WxH.
void checkViewerScript(const std::vector<std::string>& script);

}  // namespace polytile
