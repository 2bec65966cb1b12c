#pragma once
// The --max-memory budget: big allocations are checked against it up front, so an absurd
// resolution fails with the number it would need instead of exhausting the machine.
#include <cstdint>
#include <string_view>

namespace polytile {

// Half of the machine's physical memory.
uint64_t defaultMemoryBudget();

// Throws polytile::Error ("<what> needs 12.3 GiB, more than --max-memory 8.0 GiB") when
// `needed_bytes` exceeds `budget_bytes` (0 = defaultMemoryBudget()).
void checkMemoryBudget(uint64_t needed_bytes, uint64_t budget_bytes, std::string_view what);

// Parses "512M", "8G", "1.5GiB", "1000000" (bytes). Throws polytile::Error on bad input.
uint64_t parseByteSize(std::string_view text);

}  // namespace polytile
