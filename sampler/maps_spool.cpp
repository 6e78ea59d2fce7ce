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

}  // namespace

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
    if (std::fwrite(m_memory.data(), sizeof(float), m_memory.size(), m_file) != m_memory.size())
        return io_error("cannot write");
    m_memory = std::vector<float>();
    return {};
}

Status MapsSpool::append(std::span<const float> rows) {
    if (!m_file && m_memory.size() + rows.size() <= m_budget_floats) {
        m_memory.insert(m_memory.end(), rows.begin(), rows.end());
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
        if (first + out.size() > m_memory.size())
            return Error{"maps rows out of range"};
        std::copy_n(m_memory.begin() + ptrdiff_t(first), out.size(), out.begin());
        return {};
    }
    if (std::fseek(m_file, long(first * sizeof(float)), SEEK_SET) != 0 ||
        std::fread(out.data(), sizeof(float), out.size(), m_file) != out.size())
        return io_error("cannot read");
    return {};
}

}  // namespace pixent
