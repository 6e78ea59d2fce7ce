#include "sampler/maps_spool.h"

#include <cerrno>
#include <cstring>
#include <string>

namespace pixent {

MapsSpool::MapsSpool(size_t row_floats) : m_file(std::tmpfile()), m_row_floats(row_floats) {}

MapsSpool::~MapsSpool() {
    if (m_file)
        std::fclose(m_file);
}

Status MapsSpool::append(std::span<const float> rows) {
    if (!m_file)
        return Error{std::string("cannot create a temporary file: ") + std::strerror(errno)};
    if (std::fseek(m_file, 0, SEEK_END) != 0 ||
        std::fwrite(rows.data(), sizeof(float), rows.size(), m_file) != rows.size())
        return Error{std::string("cannot write a temporary file: ") + std::strerror(errno)};
    return {};
}

Status MapsSpool::read(size_t row0, std::span<float> out) {
    if (!m_file)
        return Error{"no temporary file"};
    const long offset = long(row0 * m_row_floats * sizeof(float));
    if (std::fseek(m_file, offset, SEEK_SET) != 0 ||
        std::fread(out.data(), sizeof(float), out.size(), m_file) != out.size())
        return Error{std::string("cannot read a temporary file: ") + std::strerror(errno)};
    return {};
}

}  // namespace pixent
