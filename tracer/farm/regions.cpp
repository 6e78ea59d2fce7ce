#include "tracer/farm/regions.h"

#include "sampler/core/output_file.h"

#include <filesystem>
#include <fstream>
#include <sstream>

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

Status write_marker(const std::string& marker, const std::vector<std::string>& files) {
    std::ostringstream text;
    for (const std::string& f : files) {
        std::error_code ec;
        const auto size = fs::file_size(f, ec);
        if (ec)
            return Error{f + ": missing after its step: " + ec.message()};
        text << size << " " << f << "\n";
    }
    return write_text_file(marker, text.str());
}

bool marker_valid(const std::string& marker) {
    std::ifstream in(marker);
    if (!in)
        return false;
    std::string line;
    int files = 0;
    while (std::getline(in, line)) {
        std::istringstream fields(line);
        uintmax_t size = 0;
        std::string path;
        if (!(fields >> size) || !std::getline(fields >> std::ws, path))
            return false;
        std::error_code ec;
        if (fs::file_size(path, ec) != size || ec)
            return false;
        ++files;
    }
    return files > 0;
}

} // namespace pixent::farm
