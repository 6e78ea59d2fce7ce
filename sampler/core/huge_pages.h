// pixent: an allocator for large buffers that are filled once, such as the maps rows
// kept until the maps file is written. Blocks of 2 MiB and more are aligned to 2 MiB
// and advised to the kernel as transparent huge pages (madvise(MADV_HUGEPAGE)), so
// that filling them costs one page fault per 2 MiB rather than one per 4 KiB. Where
// the kernel has transparent huge pages off, the advice is ignored and nothing else
// changes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <vector>

#include <sys/mman.h>

namespace pixent {

// Asks for huge pages on the whole 2 MiB pages inside [begin, begin + bytes), memory
// about to be filled that someone else allocated. Only advice: where the range is
// smaller than a huge page, or the kernel declines, nothing changes.
inline void advise_huge_pages(void* begin, size_t bytes) {
    constexpr uintptr_t huge = uintptr_t(2) << 20;
    const uintptr_t lo = (reinterpret_cast<uintptr_t>(begin) + huge - 1) & ~(huge - 1);
    const uintptr_t hi = (reinterpret_cast<uintptr_t>(begin) + bytes) & ~(huge - 1);
    if (hi > lo)
        ::madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
}

template <typename T>
struct HugePageAllocator {
    using value_type = T;
    static constexpr size_t kHugePage = size_t(2) << 20;

    HugePageAllocator() = default;
    template <typename U>
    HugePageAllocator(const HugePageAllocator<U>&) {}

    T* allocate(size_t n) {
        if (n > size_t(-1) / sizeof(T))
            throw std::bad_alloc();
        const size_t bytes = n * sizeof(T);
        if (bytes < kHugePage)
            return static_cast<T*>(::operator new(bytes));
        const size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
        void* p = std::aligned_alloc(kHugePage, rounded);
        if (!p)
            throw std::bad_alloc();
        ::madvise(p, rounded, MADV_HUGEPAGE);
        return static_cast<T*>(p);
    }
    void deallocate(T* p, size_t n) {
        if (n * sizeof(T) < kHugePage)
            ::operator delete(p);
        else
            std::free(p);
    }
    template <typename U>
    bool operator==(const HugePageAllocator<U>&) const {
        return true;
    }
};

template <typename T>
using HugePageVector = std::vector<T, HugePageAllocator<T>>;

} // namespace pixent
