#pragma once
// Outputs are written to a temporary file beside the target and renamed into place, so an
// interrupted or failed run never leaves a partial file and keeps any previous output.
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string_view>

namespace polytile {

// Calls `write` with a binary stream on "<path>.tmp-<pid>", then renames it over `path`.
// On any failure (write throws, the stream fails, rename fails) the temporary is removed and
// polytile::Error is thrown; `path` is untouched.
void writeFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write);

// Same, for bytes already in memory.
void writeFileAtomically(const std::filesystem::path& path, std::string_view bytes);

}  // namespace polytile
