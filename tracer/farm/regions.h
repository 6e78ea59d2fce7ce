// pixent on a farm (docs/farm.md): the frame cut into regions, the files of each
// region's steps under DIR/regions, and the markers that say a step is done.
#pragma once

#include "sampler/core/expected.h"

#include <Imath/ImathBox.h>

#include <string>
#include <vector>

namespace pixent::farm {

// A region of the grid: column i, row j, its window of the full frame (inclusive
// bounds, docs/file-formats.md section 1) and its name "r-<i>-<j>".
struct Region {
    int i = 0, j = 0;
    Imath::Box2i window;
    std::string name;
    int width() const { return window.max.x - window.min.x + 1; }
    int height() const { return window.max.y - window.min.y + 1; }
};

// A frame of width x height cut into `columns` x `rows` regions of near-equal sizes,
// row after row.
Expected<std::vector<Region>> grid_regions(int width, int height, int columns, int rows);
// The same with regions of region_width x region_height, the last column and row
// narrower where the frame does not divide.
Expected<std::vector<Region>> sized_regions(int width, int height, int region_width,
                                            int region_height);

// The files of a run in `out_dir` (an absolute path), pass p = 1..K, refinement p =
// 1..K-1 measuring pass p.
struct Layout {
    std::string out_dir;

    std::string path(const std::string& name) const; // out_dir/name
    std::string regions_dir() const;                 // out_dir/regions
    // The merged flat image of pass p of K: out_dir/passP.exr, the last out_dir/final.exr
    std::string merged_image(int p, int K) const;
    std::string file(const Region& r, const std::string& what) const;
    std::string image(const Region& r, int p) const;     // r.passP.exr
    std::string deep(const Region& r, int p) const;      // r.passP.deep.exr
    std::string maps(const Region& r, int p) const;      // r.mapsP.exr
    std::string entropies(const Region& r, int p) const; // r.entropyP.bin
    std::string spp(const Region& r, int p) const;       // r.sppP.exr
    std::string pass_done(const Region& r, int p) const; // r.passP.done
    std::string allocation_done(int p) const;            // regions/allocP.done
    std::string merge_done() const;                      // regions/merge.done
    std::string settings() const;                        // regions/settings.txt
    std::string jobs() const;                            // regions/jobs.txt
};

// A step's completion marker: each output's size and zlib CRC-32 ("SIZE CRC PATH" a
// line), written after the outputs' atomic renames and atomically itself.
Status write_marker(const std::string& marker, const std::vector<std::string>& files);
// Fails, naming the file, unless `marker` exists and every file it lists has the size
// and the CRC-32 it records: a file missing, truncated or rewritten since is not done.
Status check_marker(const std::string& marker);
bool marker_valid(const std::string& marker);

// Writes `text` to `path` atomically.
Status write_text_file(const std::string& path, const std::string& text);
// The file's text, or "" when it cannot be read.
std::string read_text_file(const std::string& path);

} // namespace pixent::farm
