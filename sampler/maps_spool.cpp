#include "sampler/maps_spool.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string>

namespace pixent {

namespace {

Error io_error(const char* what) {
    return Error{std::string(what) + " a temporary file: " + std::strerror(errno)};
}

} // namespace

MapsSpool::MapsSpool(size_t row_floats, size_t memory_budget)
    : m_row_floats(row_floats), m_budget_floats(memory_budget / sizeof(float)) {}

MapsSpool::~MapsSpool() {
    if (m_file)
        std::fclose(m_file);
}

Status MapsSpool::spill() {
    m_file = std::tmpfile();
    if (!m_file)
        return io_error("cannot create");
    for (const HugePageVector<float>& block : m_blocks)
        if (std::fwrite(block.data(), sizeof(float), block.size(), m_file) !=
            block.size())
            return io_error("cannot write");
    m_blocks = {};
    m_block_rows = {};
    return {};
}

Status MapsSpool::append(std::span<const float> rows) {
    if (!m_file && m_memory_floats + rows.size() <= m_budget_floats) {
        m_block_rows.push_back(m_memory_floats / m_row_floats);
        m_blocks.emplace_back(rows.begin(), rows.end());
        m_memory_floats += rows.size();
        return {};
    }
    if (!m_file)
        if (Status s = spill(); !s)
            return s;
    if (std::fseek(m_file, 0, SEEK_END) != 0 ||
        std::fwrite(rows.data(), sizeof(float), rows.size(), m_file) != rows.size())
        return io_error("cannot write");
    return {};
}

Status MapsSpool::read(size_t row0, std::span<float> out) {
    const size_t first = row0 * m_row_floats;
    if (!m_file) {
        if (first + out.size() > m_memory_floats)
            return Error{"maps rows out of range"};
        // The block holding row0, then the ones after it.
        size_t b =
            size_t(std::upper_bound(m_block_rows.begin(), m_block_rows.end(), row0) -
                   m_block_rows.begin()) -
            1;
        size_t offset = first - m_block_rows[b] * m_row_floats, done = 0;
        while (done < out.size()) {
            const HugePageVector<float>& block = m_blocks[b];
            const size_t n = std::min(block.size() - offset, out.size() - done);
            std::copy_n(block.begin() + ptrdiff_t(offset), n,
                        out.begin() + ptrdiff_t(done));
            done += n;
            offset = 0;
            ++b;
        }
        return {};
    }
    if (std::fseek(m_file, long(first * sizeof(float)), SEEK_SET) != 0 ||
        std::fread(out.data(), sizeof(float), out.size(), m_file) != out.size())
        return io_error("cannot read");
    return {};
}

} // namespace pixent
