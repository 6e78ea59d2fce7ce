// commit_in_order: two outputs, both or neither.
#include "sampler/core/output_file.h"
#include "tests/support/scratch.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;
using namespace pixent;

namespace {

class CommitInOrder : public ::testing::Test {
protected:
    void SetUp() override { m_dir = pixent::test::scratch_dir(); }

    // A file written whole at its temporary name, with its commit and discard
    PendingOutput pending(const std::string& name, const std::string& text) {
        const std::string path = (m_dir / name).string();
        const std::string tmp = temporary_path(path);
        std::ofstream(tmp) << text;
        return {path, [tmp, path] { return commit_temporary(tmp, path); },
                [tmp] { fs::remove(tmp); }};
    }
    size_t files() const {
        return size_t(
            std::distance(fs::directory_iterator(m_dir), fs::directory_iterator()));
    }
    fs::path m_dir;
};

TEST_F(CommitInOrder, CommitsBoth) {
    const PendingOutput first = pending("a.txt", "a");
    const Status s = commit_in_order(
        first, [&]() -> Expected<PendingOutput> { return pending("b.txt", "b"); });
    ASSERT_TRUE(s) << s.error();
    EXPECT_TRUE(fs::exists(m_dir / "a.txt"));
    EXPECT_TRUE(fs::exists(m_dir / "b.txt"));
    EXPECT_EQ(files(), 2u); // no temporary file left
}

TEST_F(CommitInOrder, ASecondThatFailsToEncodeTakesTheFirstWithIt) {
    const PendingOutput first = pending("a.txt", "a");
    const Status s = commit_in_order(
        first, []() -> Expected<PendingOutput> { return Error{"b.txt: disk full"}; });
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error(), "b.txt: disk full");
    EXPECT_EQ(files(), 0u);
}

TEST_F(CommitInOrder, AFirstThatFailsToCommitDiscardsTheSecond) {
    PendingOutput first = pending("a.txt", "a");
    first.commit = [] { return Status(Error{"a.txt: cannot write"}); };
    first.discard();
    const Status s = commit_in_order(
        first, [&]() -> Expected<PendingOutput> { return pending("b.txt", "b"); });
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error(), "a.txt: cannot write");
    EXPECT_EQ(files(), 0u);
}

TEST_F(CommitInOrder, NoSecondFile) {
    const PendingOutput first = pending("a.txt", "a");
    const Status s = commit_in_order(
        first, []() -> Expected<PendingOutput> { return PendingOutput{}; });
    ASSERT_TRUE(s) << s.error();
    EXPECT_EQ(files(), 1u);
}

} // namespace
