#include "core/atomic_file.h"

#include <unistd.h>

#include <fstream>
#include <string>
#include <system_error>

#include "core/error.h"
#include "core/interrupt.h"

namespace polytile {

void writeFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write) {
  std::filesystem::path temporary = path;
  temporary += ".tmp-" + std::to_string(::getpid());
  std::ofstream stream;
  // Registered while it exists, so an interrupt (core/interrupt.h) removes it too.
  createTemporaryFile(temporary,
                      [&] { stream.open(temporary, std::ios::binary | std::ios::trunc); });
  auto discard = [&] {
    finishTemporaryFile(temporary, [&] {
      std::error_code ignored;
      std::filesystem::remove(temporary, ignored);
    });
  };
  try {
    if (!stream) throw Error("cannot write " + path.string() + ": cannot create a file there");
    write(stream);
    stream.flush();
    if (!stream) throw Error("cannot write " + path.string() + ": write failed (disk full?)");
    stream.close();
    if (!stream) throw Error("cannot write " + path.string() + ": write failed (disk full?)");
    std::error_code error, ignored;
    finishTemporaryFile(temporary, [&] {
      std::filesystem::rename(temporary, path, error);
      if (error) std::filesystem::remove(temporary, ignored);
    });
    if (error) throw Error("cannot write " + path.string() + ": " + error.message());
  } catch (...) {
    stream.close();
    discard();
    throw;
  }
}

void writeFileAtomically(const std::filesystem::path& path, std::string_view bytes) {
  writeFileAtomically(path, [&](std::ostream& stream) {
    stream.write(bytes.data(), std::streamsize(bytes.size()));
  });
}

}  // namespace polytile
