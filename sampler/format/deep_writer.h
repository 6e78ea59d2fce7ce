// The deep ray-sample file (docs/file-formats.md section 2): a deep scanline OpenEXR
// file with one sample per ray, sorted front to back by Z, A = 1/(n-i) and
// R,G,B premultiplied by A, so that deep compositing gives the mean ray.
#pragma once

#include "sampler/core/output_file.h"
#include "sampler/format/deep_reader.h"
#include "sampler/format/deep_schema.h"
#include "sampler/format/exr_stream.h"

#include <OpenEXR/ImfDeepScanLineOutputFile.h>

#include <Imath/half.h>

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace pixent {

// A block as the deep file holds it, once the writer has laid it out: rows
// [y_begin, y_end) of the data window, each pixel's samples offsets[p] .. offsets[p + 1]
// of the channel arrays, sorted front to back, R, G, B premultiplied by A.
struct DeepBlockLayout {
    int y_begin = 0, y_end = 0, width = 0;
    std::span<const size_t> offsets;
    const std::array<std::vector<float>, kDeepFloatChannelCount>& floats; // R .. distance
    const std::array<std::vector<half>, kDeepHalfChannelCount>& halves;   // N.X ..
};

class DeepWriter {
public:
    // Opens a temporary file beside `path`; `finish` renames it to `path`,
    // and the destructor removes it if `finish` was not reached. Every message names
    // `path`.
    static Expected<std::unique_ptr<DeepWriter>> create(const std::string& path,
                                                        int width, int height,
                                                        const DeepFileInfo& info,
                                                        DeepCompression compression);
    // The same for the pixels of `data_window` (inclusive bounds) inside a full frame of
    // `width` x `height`, its display window. Blocks count rows and columns from the
    // data window's top left corner.
    static Expected<std::unique_ptr<DeepWriter>> create(const std::string& path,
                                                        int width, int height,
                                                        const Imath::Box2i& data_window,
                                                        const DeepFileInfo& info,
                                                        DeepCompression compression);
    // A writer that writes no file and only keeps the rays in `image` (keep_in), or,
    // without one, only shows its blocks to the observer (observe); close and commit do
    // nothing.
    static std::unique_ptr<DeepWriter> create_in_memory(int width, int height,
                                                        const Imath::Box2i& data_window,
                                                        const DeepFileInfo& info,
                                                        std::shared_ptr<DeepImage> image);
    ~DeepWriter();
    DeepWriter(const DeepWriter&) = delete;
    DeepWriter& operator=(const DeepWriter&) = delete;

    // Also keeps every block written in `image`, as DeepReader would read it from the
    // file: its header is the file's, and its chunks the blocks. Call before the first
    // write; the blocks must then all have the first one's rows, but the last.
    void keep_in(std::shared_ptr<DeepImage> image);

    // Shows every block, laid out, to `observer` before it is written, on the thread
    // that writes it. Call before the first write.
    void observe(std::function<void(const DeepBlockLayout&)> observer) {
        m_observer = std::move(observer);
    }

    // Writes the next rows; blocks must come top to bottom and cover the
    // image. Samples need not be sorted.
    Status write(const RowBlock& block);
    // close() then commit().
    Status finish();
    // The two halves of finish(). close() writes the offset table and closes the
    // file, still at its temporary name; commit() (fsync, rename, fsync of the folder)
    // is the half that waits on the disk, and may run on another thread.
    Status close();
    Status commit();

private:
    DeepWriter() = default;
    // The block just laid out in the channel arrays, into m_image.
    Status keep_block(const RowBlock& block);

    std::string m_path, m_temporary;
    bool m_closed = false, m_committed = false;
    int m_width = 0, m_height = 0, m_next_row = 0; // of the data window
    Imath::V2i m_origin{0, 0};                     // its top left corner
    // Paced by the sample bytes handed to OpenEXR: a 32 MiB step is about 10 MiB of
    // ZIPS file.
    std::optional<WritebackPacer> m_writeback;
    // Why a write failed: the stream's cause (a full disk), else OpenEXR's message.
    Error failure(const std::exception& e) const;
    std::unique_ptr<CheckedExrStream> m_stream;          // outlives m_file
    std::unique_ptr<Imf::DeepScanLineOutputFile> m_file; // none in memory alone
    Imf::Header m_header;
    std::shared_ptr<DeepImage> m_image; // see keep_in
    std::function<void(const DeepBlockLayout&)> m_observer;
    // A block's channels and OpenEXR's per-pixel pointers into them, kept from
    // block to block so that their pages stay mapped.
    std::vector<unsigned> m_counts;
    std::array<std::vector<float>, kDeepFloatChannelCount>
        m_float; // R, G, B, A, Z, distance
    std::array<std::vector<half>, kDeepHalfChannelCount> m_half; // N.X, N.Y, N.Z, cos
    std::array<std::vector<char*>, kDeepChannelCount> m_pointers;
};

} // namespace pixent
