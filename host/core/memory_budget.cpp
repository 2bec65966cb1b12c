#include "core/memory_budget.h"

#include <unistd.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/error.h"

namespace polytile {

static std::string gibibytes(uint64_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f GiB", double(bytes) / double(1ull << 30));
  return text;
}

uint64_t defaultMemoryBudget() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page_size = ::sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page_size <= 0) return 4ull << 30;
  return uint64_t(pages) * uint64_t(page_size) / 2;
}

void checkMemoryBudget(uint64_t needed_bytes, uint64_t budget_bytes, std::string_view what) {
  const uint64_t budget = budget_bytes ? budget_bytes : defaultMemoryBudget();
  if (needed_bytes > budget)
    throw Error(std::string(what) + " needs " + gibibytes(needed_bytes) + ", more than --max-memory " +
                gibibytes(budget));
}

uint64_t parseByteSize(std::string_view text) {
  const std::string input(text);
  size_t used = 0;
  double value = 0;
  try {
    value = std::stod(input, &used);
  } catch (...) {
    throw Error("cannot read '" + input + "' as a size (examples: 512M, 8G)");
  }
  std::string suffix = input.substr(used);
  for (char& c : suffix) c = char(std::toupper(static_cast<unsigned char>(c)));
  double scale = 1;
  if (suffix == "" || suffix == "B") scale = 1;
  else if (suffix == "K" || suffix == "KB" || suffix == "KIB") scale = 1024.0;
  else if (suffix == "M" || suffix == "MB" || suffix == "MIB") scale = 1024.0 * 1024;
  else if (suffix == "G" || suffix == "GB" || suffix == "GIB") scale = 1024.0 * 1024 * 1024;
  else if (suffix == "T" || suffix == "TB" || suffix == "TIB") scale = 1024.0 * 1024 * 1024 * 1024;
  else throw Error("cannot read '" + input + "' as a size (examples: 512M, 8G)");
  const double bytes = value * scale;
  if (!std::isfinite(bytes) || bytes < 1 || bytes > 1e18)
    throw Error("size '" + input + "' is out of range");
  return uint64_t(bytes);
}

}  // namespace polytile
