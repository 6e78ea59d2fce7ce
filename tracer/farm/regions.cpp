#include "tracer/farm/regions.h"

#include "sampler/core/output_file.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <vector>
#include <zlib.h>

namespace fs = std::filesystem;

namespace pixent::farm {

namespace {

Region make_region(int i, int j, int x0, int y0, int x1, int y1) {
    return Region{i, j, Imath::Box2i(Imath::V2i(x0, y0), Imath::V2i(x1, y1)),
                  "r-" + std::to_string(i) + "-" + std::to_string(j)};
}

} // namespace

Expected<std::vector<Region>> grid_regions(int width, int height, int columns, int rows) {
    if (columns < 1 || rows < 1 || columns > width || rows > height)
        return Error{"--regions " + std::to_string(columns) + "x" + std::to_string(rows) +
                     ": a grid of at least 1x1 and at most one pixel a region of the " +
                     std::to_string(width) + "x" + std::to_string(height) + " frame"};
    std::vector<Region> regions;
    for (int j = 0; j < rows; ++j)
        for (int i = 0; i < columns; ++i)
            regions.push_back(make_region(i, j, int(int64_t(width) * i / columns),
                                          int(int64_t(height) * j / rows),
                                          int(int64_t(width) * (i + 1) / columns) - 1,
                                          int(int64_t(height) * (j + 1) / rows) - 1));
    return regions;
}

Expected<std::vector<Region>> sized_regions(int width, int height, int region_width,
                                            int region_height) {
    if (region_width < 1 || region_height < 1)
        return Error{"--region-size: width and height must be positive"};
    std::vector<Region> regions;
    for (int j = 0, y = 0; y < height; ++j, y += region_height)
        for (int i = 0, x = 0; x < width; ++i, x += region_width)
            regions.push_back(make_region(i, j, x, y,
                                          std::min(width, x + region_width) - 1,
                                          std::min(height, y + region_height) - 1));
    return regions;
}

std::string Layout::path(const std::string& name) const {
    return (fs::path(out_dir) / name).string();
}
std::string Layout::regions_dir() const {
    return path("regions");
}
std::string Layout::file(const Region& r, const std::string& what) const {
    return (fs::path(regions_dir()) / (r.name + "." + what)).string();
}
std::string Layout::merged_image(int p, int K) const {
    return path(p == K ? "final.exr" : "pass" + std::to_string(p) + ".exr");
}
std::string Layout::image(const Region& r, int p) const {
    return file(r, "pass" + std::to_string(p) + ".exr");
}
std::string Layout::deep(const Region& r, int p) const {
    return file(r, "pass" + std::to_string(p) + ".deep.exr");
}
std::string Layout::maps(const Region& r, int p) const {
    return file(r, "maps" + std::to_string(p) + ".exr");
}
std::string Layout::entropies(const Region& r, int p) const {
    return file(r, "entropy" + std::to_string(p) + ".bin");
}
std::string Layout::spp(const Region& r, int p) const {
    return file(r, "spp" + std::to_string(p) + ".exr");
}
std::string Layout::pass_done(const Region& r, int p) const {
    return file(r, "pass" + std::to_string(p) + ".done");
}
std::string Layout::allocation_done(int p) const {
    return (fs::path(regions_dir()) / ("alloc" + std::to_string(p) + ".done")).string();
}
std::string Layout::merge_done() const {
    return (fs::path(regions_dir()) / "merge.done").string();
}
std::string Layout::settings() const {
    return (fs::path(regions_dir()) / "settings.txt").string();
}
std::string Layout::jobs() const {
    return (fs::path(regions_dir()) / "jobs.txt").string();
}

Status write_text_file(const std::string& path, const std::string& text) {
    return write_atomically(path, [&](const std::string& tmp) -> Status {
        std::ofstream out(tmp, std::ios::binary);
        out << text;
        out.close();
        if (!out)
            return Error{"cannot write"};
        return {};
    });
}

std::string read_text_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    return in ? text.str() : std::string();
}

namespace {

// zlib's CRC-32 of the whole file, read in 1 MiB pieces; nullopt if it cannot be read.
std::optional<uint32_t> file_crc32(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in)
        return std::nullopt;
    std::vector<char> buffer(size_t(1) << 20);
    uLong crc = ::crc32(0L, Z_NULL, 0);
    while (in) {
        in.read(buffer.data(), std::streamsize(buffer.size()));
        const std::streamsize n = in.gcount();
        if (n > 0)
            crc = ::crc32(crc, reinterpret_cast<const Bytef*>(buffer.data()), uInt(n));
    }
    if (in.bad())
        return std::nullopt;
    return uint32_t(crc);
}

} // namespace

Status write_marker(const std::string& marker, const std::vector<std::string>& files) {
    std::ostringstream text;
    for (const std::string& f : files) {
        std::error_code ec;
        const auto size = fs::file_size(f, ec);
        if (ec)
            return Error{f + ": missing after its step: " + ec.message()};
        const auto crc = file_crc32(f);
        if (!crc)
            return Error{f + ": cannot read back after its step"};
        char hex[16];
        std::snprintf(hex, sizeof hex, "%08x", *crc);
        text << size << " " << hex << " " << f << "\n";
    }
    return write_text_file(marker, text.str());
}

Status check_marker(const std::string& marker) {
    std::ifstream in(marker);
    if (!in)
        return Error{marker + ": missing: its step has not completed"};
    std::string line;
    int files = 0;
    while (std::getline(in, line)) {
        std::istringstream fields(line);
        uintmax_t size = 0;
        std::string hex, path;
        if (!(fields >> size >> hex) || hex.size() != 8 ||
            !std::getline(fields >> std::ws, path))
            return Error{marker + ": not a completion marker (line " +
                         std::to_string(files + 1) + ")"};
        std::error_code ec;
        const auto on_disk = fs::file_size(path, ec);
        if (ec)
            return Error{path + ": missing, though " + marker + " lists it"};
        const auto crc = file_crc32(path);
        char got[16] = "";
        if (crc)
            std::snprintf(got, sizeof got, "%08x", *crc);
        if (on_disk != size || hex != got)
            return Error{path + ": changed since its step (" + marker + " records " +
                         std::to_string(size) + " bytes, CRC-32 " + hex + "; it has " +
                         std::to_string(on_disk) + ", " + got + ")"};
        ++files;
    }
    if (files == 0)
        return Error{marker + ": lists no file"};
    return {};
}

bool marker_valid(const std::string& marker) {
    return bool(check_marker(marker));
}

} // namespace pixent::farm
