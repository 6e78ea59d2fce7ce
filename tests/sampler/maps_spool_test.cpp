// MapsSpool: the maps rows held until the maps file is written, in memory up to a budget
// and in a temporary file past it.
#include "sampler/maps_spool.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

namespace pixent {
namespace {

// Rows of `row_floats` floats numbered from `first`: float k of row y is y * 1000 + k.
std::vector<float> rows(size_t first, size_t count, size_t row_floats) {
    std::vector<float> v(count * row_floats);
    for (size_t y = 0; y < count; ++y)
        for (size_t k = 0; k < row_floats; ++k)
            v[y * row_floats + k] = float((first + y) * 1000 + k);
    return v;
}

// Appends `total` rows in blocks of `block` rows, and reads them all back at every row.
void round_trip(MapsSpool& spool, size_t total, size_t block, size_t row_floats) {
    for (size_t y = 0; y < total; y += block)
        ASSERT_TRUE(spool.append(rows(y, std::min(block, total - y), row_floats)));
    for (size_t y = 0; y < total; ++y) {
        std::vector<float> out((total - y) * row_floats);
        ASSERT_TRUE(spool.read(y, out)) << "from row " << y;
        EXPECT_EQ(out, rows(y, total - y, row_floats)) << "from row " << y;
    }
}

TEST(MapsSpool, RowsWithinTheBudgetStayInMemoryAndReadBackAcrossBlocks) {
    const size_t row_floats = 6;
    MapsSpool spool(row_floats, 10 * row_floats * sizeof(float)); // 10 rows
    round_trip(spool, 10, 3, row_floats);                         // blocks 3, 3, 3, 1
    EXPECT_FALSE(spool.spilled());
}

TEST(MapsSpool, RowsPastTheBudgetGoToDiskAndReadBackTheSame) {
    const size_t row_floats = 6;
    MapsSpool spool(row_floats, 10 * row_floats * sizeof(float));
    round_trip(spool, 11, 3, row_floats); // the fourth block would make 12 rows
    EXPECT_TRUE(spool.spilled());
}

TEST(MapsSpool, ReadingPastTheRowsFails) {
    MapsSpool spool(4);
    ASSERT_TRUE(spool.append(rows(0, 2, 4)));
    std::vector<float> out(3 * 4);
    EXPECT_FALSE(spool.read(0, out));
}

// The budget's rule: a 1920x1080 frame's maps, every channel of the maps file, stay in
// memory, whatever the channels now number; a 3840x2160 frame's go to disk.
TEST(MapsSpool, AFullHdFramesMapsStayInMemoryAndA4kFramesDoNot) {
    const size_t hd_row = size_t(1920) * kMapChannelCount;
    MapsSpool hd(hd_row);
    const std::vector<float> block(size_t(60) * hd_row, 0.5f); // 60 rows a block
    for (int y = 0; y < 1080; y += 60)
        ASSERT_TRUE(hd.append(block));
    EXPECT_FALSE(hd.spilled());

    // A 4K frame's rows pass the budget at a quarter of the frame.
    const size_t uhd_row = size_t(3840) * kMapChannelCount;
    MapsSpool uhd(uhd_row);
    const std::vector<float> uhd_block(size_t(60) * uhd_row, 0.5f);
    for (int y = 0; y < 600 && !uhd.spilled(); y += 60)
        ASSERT_TRUE(uhd.append(uhd_block));
    EXPECT_TRUE(uhd.spilled());
}

} // namespace
} // namespace pixent
