// pixent: the memory limit every program and the plugin apply to their inputs before
// allocating for them.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

namespace pixent {

// The default --max-memory (and pixent:max_memory): half of physical memory, room for
// the OS and for the libraries' own buffers. 0 when the size cannot be found.
uint64_t default_max_memory();

// "512M", "2G", "65536", "1.5K": bytes with an optional K, M or G suffix (powers of
// 1024). nullopt for anything else, negative values included.
std::optional<uint64_t> parse_memory_size(std::string_view text);

// Hands the allocator's free pages back to the system (glibc's malloc_trim), once a
// step's buffers are freed: the holes they leave in the heap stay resident otherwise.
void release_free_memory();

} // namespace pixent
