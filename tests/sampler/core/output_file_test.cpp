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

namespace {

// /dev/full takes no byte: the write, not a later close, says why.
TEST(CheckedFile, AFullDeviceIsAnErrorNamingTheCause) {
    EXPECT_EQ(pixent::write_whole_file("/dev/full", "rays 8\n").error(),
              "no space left on device");
    pixent::CheckedFile file;
    ASSERT_TRUE(file.open("/dev/full"));
    EXPECT_FALSE(file.write("x", 1));
    EXPECT_FALSE(file.write("y", 1)); // the first error stays
    EXPECT_EQ(file.close().error(), "no space left on device");
}

TEST(CheckedFile, WritesEveryByte) {
    const std::string path = pixent::test::scratch_path("whole.txt");
    ASSERT_TRUE(pixent::write_whole_file(path, "rays 8\n"));
    std::ifstream in(path);
    std::string text((std::istreambuf_iterator<char>(in)), {});
    EXPECT_EQ(text, "rays 8\n");
    EXPECT_EQ(pixent::write_whole_file("/nonexistent-folder/x.txt", "x").error(),
              "no such file or directory");
}

} // namespace
