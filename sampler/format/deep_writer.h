// The deep ray-sample file (docs/file-formats.md section 2): a deep scanline OpenEXR
// file with one sample per ray, sorted front to back by Z, A = 1/(n-i) and
// R,G,B premultiplied by A, so that deep compositing gives the mean ray.
#pragma once

#include "sampler/core/output_file.h"
#include "sampler/format/deep_schema.h"

#include <OpenEXR/ImfDeepScanLineOutputFile.h>

#include <Imath/ImathMatrix.h>
#include <Imath/half.h>

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace pixent {

enum class DeepCompression { None, Rle, Zips };
// "none", "rle" or "zips"
std::optional<DeepCompression> parse_deep_compression(const std::string& name);

struct DeepFileInfo {
    int spp = 0;                    // pixent:spp, rays per pixel of a uniform pass, or 0
    uint32_t seed = 0;              // pixent:seed
    std::string scene;              // pixent:scene
    std::string camera;             // pixent:camera
    int max_depth = 5;              // pixent:max_depth
    Imath::V3f background{0, 0, 0}; // pixent:background
    Imath::M44f world_to_camera, world_to_ndc;
};

class DeepWriter {
public:
    // Opens a temporary file beside `path`; `finish` renames it to `path`,
    // and the destructor removes it if `finish` was not reached.
    static std::unique_ptr<DeepWriter> create(const std::string& path, int width,
                                              int height, const DeepFileInfo& info,
                                              DeepCompression compression,
                                              std::string& error);
    ~DeepWriter();
    DeepWriter(const DeepWriter&) = delete;
    DeepWriter& operator=(const DeepWriter&) = delete;

    // Writes the next rows; blocks must come top to bottom and cover the
    // image. Samples need not be sorted.
    bool write(const RowBlock& block, std::string& error);
    // close() then commit().
    bool finish(std::string& error);
    // The two halves of finish(). close() writes the offset table and closes the
    // file, still at its temporary name; commit() (fsync, rename, fsync of the folder)
    // is the half that waits on the disk, and may run on another thread.
    bool close(std::string& error);
    bool commit(std::string& error);

private:
    DeepWriter() = default;

    std::string m_path, m_temporary;
    bool m_closed = false, m_committed = false;
    int m_width = 0, m_height = 0, m_next_row = 0;
    // Paced by the sample bytes handed to OpenEXR: a 32 MiB step is about 10 MiB of
    // ZIPS file.
    std::optional<WritebackPacer> m_writeback;
    std::unique_ptr<Imf::DeepScanLineOutputFile> m_file;
    // A block's channels and OpenEXR's per-pixel pointers into them, kept from
    // block to block so that their pages stay mapped.
    std::vector<unsigned> m_counts;
    std::array<std::vector<float>, 6> m_float; // R, G, B, A, Z, distance
    std::array<std::vector<half>, 4> m_half;   // N.X, N.Y, N.Z, cos
    std::array<std::vector<char*>, 10> m_pointers;
};

} // namespace pixent
