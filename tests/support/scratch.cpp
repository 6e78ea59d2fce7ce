#include "tests/support/scratch.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <system_error>
#include <unistd.h>

namespace pixent::test {

namespace fs = std::filesystem;

namespace {

void remove(fs::path& dir) {
    std::error_code ec;
    if (!dir.empty())
        fs::remove_all(dir, ec);
    dir.clear();
}

// Removes the folders made for a test once it has ended (after its fixture's TearDown
// and destructor), and those made for a suite once the suite has.
class ScratchCleaner : public ::testing::EmptyTestEventListener {
public:
    fs::path test_dir, suite_dir;

    void OnTestEnd(const ::testing::TestInfo&) override { remove(test_dir); }
    void OnTestSuiteEnd(const ::testing::TestSuite&) override { remove(suite_dir); }
};

ScratchCleaner& cleaner() {
    // gtest owns the listener once appended.
    static ScratchCleaner* c = [] {
        auto* listener = new ScratchCleaner;
        ::testing::UnitTest::GetInstance()->listeners().Append(listener);
        return listener;
    }();
    return *c;
}

std::string program_name() {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    return ec ? std::string("test") : exe.filename().string();
}

} // namespace

fs::path scratch_dir() {
    const ::testing::UnitTest& unit = *::testing::UnitTest::GetInstance();
    const ::testing::TestInfo* test = unit.current_test_info();
    const ::testing::TestSuite* suite = unit.current_test_suite();
    std::string name = test ? std::string(test->test_suite_name()) + "." + test->name()
                       : suite
                           ? std::string(suite->name()) + "." + std::to_string(::getpid())
                           : std::string("none");
    std::replace(name.begin(), name.end(), '/', '_');
    const fs::path dir = fs::path(PIXENT_TEST_SCRATCH_ROOT) / program_name() / name;
    ScratchCleaner& c = cleaner();
    fs::path& made = test ? c.test_dir : c.suite_dir;
    std::error_code ec;
    if (made != dir || !fs::is_directory(dir, ec)) {
        fs::remove_all(dir, ec);
        fs::create_directories(dir);
        made = dir;
    }
    return dir;
}

std::string scratch_path(const std::string& name) {
    return (scratch_dir() / name).string();
}

} // namespace pixent::test
