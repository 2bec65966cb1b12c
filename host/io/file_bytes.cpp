#include "io/file_bytes.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <system_error>

#include "core/error.h"

namespace polytile {

namespace fs = std::filesystem;

std::string readFileBytes(const fs::path& path, const std::string& what, uint64_t max_bytes,
                          const std::string& limit_note) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (status.type() == fs::file_type::not_found) throw Error(what + ": cannot open: the file does not exist");
  if (ec) throw Error(what + ": cannot open: " + ec.message());
  if (!fs::is_regular_file(status)) throw Error(what + ": cannot open: not a regular file");
  const uint64_t size = fs::file_size(path, ec);
  if (ec) throw Error(what + ": cannot read: " + ec.message());
  if (size > max_bytes)
    throw Error(what + ": the file is " + std::to_string(size) + " bytes, more than the limit of " +
                std::to_string(max_bytes) + " bytes" + limit_note);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(what + ": cannot open: " + std::strerror(errno));
  std::string bytes(static_cast<size_t>(size), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  if (static_cast<uint64_t>(in.gcount()) != size)
    throw Error(what + ": cannot read the whole file (" + std::to_string(in.gcount()) + " of " +
                std::to_string(size) + " bytes)");
  return bytes;
}

}  // namespace polytile
