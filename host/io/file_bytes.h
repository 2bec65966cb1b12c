#pragma once
// Reading an input file whole, with the checks every loader needs (exists, regular, size
// limit, complete read) and one-line errors naming the file.
#include <cstdint>
#include <filesystem>
#include <string>

namespace polytile {

// The file's bytes. Throws polytile::Error "<what>: ..." when it does not exist, is not a
// regular file, is larger than `max_bytes` (the message says "bytes" + `limit_note`, e.g.
// " for an image") or cannot be read whole.
std::string readFileBytes(const std::filesystem::path& path, const std::string& what, uint64_t max_bytes,
                          const std::string& limit_note = "");

}  // namespace polytile
