// The programs' heap settings (keep_freed_memory) and the huge-page advice: what the
// kernel records for the memory, read back from /proc/self/smaps.
#include "sampler/core/cli.h"
#include "sampler/core/huge_pages.h"

#include <gtest/gtest.h>

#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace {

// The VmFlags of the mapping that holds `p` ("rd wr mr mw me ac hg ..."), or "" if none.
std::string vm_flags(const void* p) {
    std::ifstream smaps("/proc/self/smaps");
    const uintptr_t a = reinterpret_cast<uintptr_t>(p);
    std::string line;
    bool inside = false;
    while (std::getline(smaps, line)) {
        uintptr_t lo = 0, hi = 0;
        // A mapping's first line is "start-end perms ..."; its fields follow
        if (std::sscanf(line.c_str(), "%lx-%lx ", &lo, &hi) == 2) {
            inside = a >= lo && a < hi;
            continue;
        }
        if (inside && line.rfind("VmFlags:", 0) == 0)
            return line.substr(8) + " ";
    }
    return "";
}

bool advised(const void* p) {
    return vm_flags(p).find(" hg ") != std::string::npos;
}

bool transparent_huge_pages_off() {
    std::ifstream f("/sys/kernel/mm/transparent_hugepage/enabled");
    std::string s;
    std::getline(f, s);
    return s.empty() || s.find("[never]") != std::string::npos;
}

// Runs `body` in a child process (the heap settings are the whole process's) and
// returns its exit status.
template <typename Body>
int in_child(Body body) {
    std::fflush(nullptr);
    const pid_t pid = fork();
    if (pid == 0)
        _exit(body());
    int status = 0;
    waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 100;
}

// Under ASan or TSan malloc is the sanitizer's, which glibc's settings do not reach.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitizerMalloc = true;
#else
constexpr bool kSanitizerMalloc = false;
#endif

} // namespace

TEST(HugePages, AdviceCoversTheWholeHugePagesInsideTheRange) {
    if (transparent_huge_pages_off())
        GTEST_SKIP() << "transparent huge pages are off";
    constexpr size_t huge = size_t(2) << 20, bytes = 8 * huge;
    char* m = static_cast<char*>(
        mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0));
    ASSERT_NE(m, MAP_FAILED);
    // A range that starts 1 byte into a huge page and ends 1 byte into another
    const uintptr_t first =
        (reinterpret_cast<uintptr_t>(m) + huge - 1) & ~uintptr_t(huge - 1);
    char* begin = reinterpret_cast<char*>(first) + 1;
    pixent::advise_huge_pages(begin, 4 * huge);
    EXPECT_FALSE(advised(begin)) << "the partial first page is left alone";
    EXPECT_TRUE(advised(begin + huge));
    EXPECT_TRUE(advised(begin + 3 * huge - 2));
    EXPECT_FALSE(advised(begin + 4 * huge)) << "the partial last page is left alone";
    // Smaller than a huge page: nothing
    char* small = reinterpret_cast<char*>(first) + 6 * huge;
    pixent::advise_huge_pages(small, huge - 1);
    EXPECT_FALSE(advised(small));
    munmap(m, bytes);
}

TEST(HugePages, AllocatorAlignsLargeBlocks) {
    pixent::HugePageVector<float> v(size_t(3) << 20); // 12 MiB
    EXPECT_EQ(reinterpret_cast<uintptr_t>(v.data()) % (size_t(2) << 20), 0u);
    if (!transparent_huge_pages_off() && !kSanitizerMalloc) {
        EXPECT_TRUE(advised(v.data()));
    }
    pixent::HugePageVector<float> small(16);
    small[15] = 1;
    EXPECT_EQ(small[15], 1.0f);
}

TEST(KeepFreedMemory, TheHeapIsAdvisedAndKeptAfterFree) {
    if (transparent_huge_pages_off())
        GTEST_SKIP() << "transparent huge pages are off";
    if (kSanitizerMalloc)
        GTEST_SKIP() << "the sanitizer's malloc is not glibc's";
    const int status = in_child([] {
        pixent::cli::keep_freed_memory();
        // A block below the mmap threshold comes from the advised heap ...
        // (4 MiB in, past the partial huge page where the grown span begins)
        void* p = std::malloc(8 << 20);
        if (!p || !advised(static_cast<char*>(p) + (4 << 20)))
            return 1;
        // ... and, freed and asked for again, from the same place.
        std::free(p);
        void* q = std::malloc(8 << 20);
        if (q != p)
            return 2;
        std::free(q);
        return 0;
    });
    EXPECT_EQ(status, 0) << "1: not advised; 2: not reused";
}

TEST(KeepFreedMemory, NoGrowthUnderAnAddressSpaceLimit) {
    const int status = in_child([] {
        struct rlimit as {};
        getrlimit(RLIMIT_AS, &as);
        as.rlim_cur = rlim_t(8) << 30;
        if (setrlimit(RLIMIT_AS, &as) != 0)
            return 3;
        pixent::cli::keep_freed_memory();
        void* p = std::malloc(8 << 20);
        const bool hg = p && advised(static_cast<char*>(p) + (4 << 20));
        std::free(p);
        return hg ? 1 : 0;
    });
    EXPECT_EQ(status, 0) << "1: the heap was grown and advised under a limit";
}
