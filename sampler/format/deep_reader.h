// pixent: a streaming reader of deep OpenEXR files, a chunk of scanlines at a time.
#pragma once

#include "sampler/core/expected.h"
#include "sampler/format/deep_schema.h"

#include <Imath/ImathBox.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIO.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

// OpenEXR 3 names its public namespace Imf (OPENEXR_IMF_NAMESPACE); no alias, which
// clang refuses as a redefinition.

namespace pixent {

// One chunk of scanlines [y_begin, y_end) of the data window, all channels read as
// FLOAT. A channel absent from the file (or not requested) has an empty vector.
struct DeepChunk {
    int y_begin = 0, y_end = 0;
    int x_min = 0, width = 0;
    // offsets[p] .. offsets[p + 1] are pixel p's samples, p = (y - y_begin) * width + x -
    // x_min
    std::vector<uint64_t> offsets;
    std::array<std::vector<float>, kDeepChannelCount> channels;

    size_t pixel_count() const { return offsets.empty() ? 0 : offsets.size() - 1; }
    uint64_t sample_count() const { return offsets.empty() ? 0 : offsets.back(); }
    const std::vector<float>& channel(DeepChannel c) const { return channels[int(c)]; }
};

// A deep file's part held in memory as DeepReader reads it: its header and every chunk,
// rows_per_chunk scanlines each but the last (DeepWriter::keep_in fills one). What
// pixent-render keeps between passes instead of reading its deep file back.
struct DeepImage {
    Imf::Header header;
    int rows_per_chunk = 0;
    std::vector<DeepChunk> chunks;
    uint64_t samples = 0; // of every chunk

    // From now on each chunk is read `readers` more times, and its rays are freed by
    // the last of them (release), so that the next pass's rays can take their memory.
    // Call before those readers start. Until then, release does nothing.
    void share_out(int readers) const;
    // One reader is done with chunk `index`.
    void release(int index) const;
    // Whether chunk `index`'s rays are freed: reading it again is an error.
    bool released(int index) const;

private:
    mutable std::unique_ptr<std::atomic<int>[]> m_readers; // per chunk, once shared out
};

// The bytes a DeepImage of `samples` rays over `pixels` pixels holds.
inline uint64_t deep_image_bytes(uint64_t samples, uint64_t pixels) {
    return samples * kDeepChannelCount * sizeof(float) + pixels * sizeof(uint64_t);
}

struct DeepReaderOptions {
    // Channels to read; the others are skipped even when present.
    std::array<bool, kDeepChannelCount> wanted{true, true, true, true, true, true, true,
                                               true, true, true, true, true, true};
    // Refuse a file whose data window, or a chunk whose sample table, needs more bytes
    // than this (0: no limit).
    uint64_t max_memory = 0;
    // What the limit is called in messages: the option that sets it.
    std::string limit_name = "--max-memory";
    // A chunk's read is counted as its samples' buffers (4 bytes a sample per channel
    // read, and OpenEXR's unpacked block, the file's bytes a sample), plus
    // `bytes_per_ray` for each sample of its largest pixel (what the user of the chunk
    // makes of one pixel's rays), times `chunks_at_once`, the chunks held side by side.
    uint64_t bytes_per_ray = 0;
    int chunks_at_once = 1;
    // Scanlines per chunk (0: chosen from the width and the file's block size).
    int rows_per_chunk = 0;
    // The part of a multipart file to read (its number in the file, 0 for the first).
    int part = 0;
};

// One part of an OpenEXR file, as its header names it (docs/file-formats.md section 2).
struct ExrPart {
    int index = 0;
    std::string name; // "" when the header has none (a single-part file)
    std::string view; // "" when the header has none
    bool deep = false;
};

// The parts of the OpenEXR file at `path`, in the file's order, after the checks of
// check_exr_headers.
Expected<std::vector<ExrPart>> list_exr_parts(const std::string& path);
// The part `spec` names in `parts`: its number, its name, or the view of the one part
// that holds it. A spec naming none fails with a message that names `path` and lists
// the parts.
Expected<int> find_exr_part(const std::vector<ExrPart>& parts, const std::string& spec,
                            const std::string& path);
// The parts on one line: "2 parts: 0 'left' (view left, deep), 1 'right' (...)".
std::string describe_exr_parts(const std::vector<ExrPart>& parts);

// The string attributes of a deep file's header that say where it comes from, which
// the maps of it carry (docs/file-formats.md section 4).
inline constexpr const char* kSourceAttributes[] = {"view", "owner", "comments",
                                                    "Copyright"};
// Copies those of kSourceAttributes that `from` has as strings into `to`.
void copy_source_attributes(const Imf::Header& from, Imf::Header& to);

// Reads every header of the OpenEXR file at `path` through once, without allocating
// what its attributes claim, and fails on one that claims more bytes than the file
// holds: OpenEXR 3.1 allocates an attribute's claimed size before reading it. A file
// that is not OpenEXR fails ("PATH: not an OpenEXR file"), as it does in
// DeepReader::open; one that cannot be opened passes (its reader says why). It also
// refuses a part whose rows or tiles are beyond OpenEXR's int-sized buffers, or, with
// a `max_memory` (0: no limit), a flat part that needs more bytes to read whole, or a
// deep part more for one block's sample counts.
Status check_exr_headers(const std::string& path, uint64_t max_memory = 0);

// Reads one part (DeepReaderOptions::part, 0 by default) of a deep scanline or deep
// tiled OpenEXR file. Each call of read_chunk
// holds one chunk in memory, so memory grows with the width, not the height.
class DeepReader {
public:
    static Expected<std::unique_ptr<DeepReader>>
    open(const std::string& path, const DeepReaderOptions& options = {});
    // Reads the file from `stream` (e.g. bytes in memory); `name` names it in messages.
    static Expected<std::unique_ptr<DeepReader>>
    open(std::unique_ptr<Imf::IStream> stream, const std::string& name,
         const DeepReaderOptions& options = {});
    // Reads the chunks of `image`, as the file they were written to would give them;
    // `name` names it in messages. options.part and max_memory are not used, and
    // options.rows_per_chunk must be 0 or the image's.
    static Expected<std::unique_ptr<DeepReader>>
    open(std::shared_ptr<const DeepImage> image, const std::string& name,
         const DeepReaderOptions& options = {});
    ~DeepReader();

    const std::string& path() const { return m_path; }
    // The header of the part read.
    const Imf::Header& header() const;
    int part() const { return m_options.part; }
    Imath::Box2i data_window() const { return m_window; }
    int width() const { return m_window.max.x - m_window.min.x + 1; }
    int height() const { return m_window.max.y - m_window.min.y + 1; }
    bool tiled() const { return m_tiled; }
    // Present in the file (whether or not it was requested).
    bool has(DeepChannel c) const { return m_present[int(c)]; }
    int rows_per_chunk() const { return m_rows; }
    int chunk_count() const { return (height() + m_rows - 1) / m_rows; }

    // Reads chunk `index` (scanlines data_window.min.y + index * rows_per_chunk ...).
    // Not thread-safe: call from one thread at a time.
    Status read_chunk(int index, DeepChunk& chunk);
    // Chunk `index` itself, every channel, when the reader reads a DeepImage; null when
    // it reads a file, there is no such chunk or its rays are freed (read_chunk then
    // says why).
    const DeepChunk* held_chunk(int index) const;
    // This reader is done with chunk `index` (DeepImage::release); nothing from a file.
    void release_held(int index) const;
    // Reads only the sample counts of chunk `index` (chunk.offsets); no channel data.
    Status read_chunk_counts(int index, DeepChunk& chunk);
    // Sets DeepReaderOptions::bytes_per_ray and chunks_at_once, for the reads to come
    // and for the readers reopen() makes.
    void count_reads(uint64_t bytes_per_ray, int chunks_at_once);

    // Whether reopen() can open the file again: the reader was opened by path or
    // reads an image in memory.
    bool can_reopen() const { return m_can_reopen; }
    // A second reader of the same file with the same options, so that another thread
    // reads other chunks at the same time. Fails if the file no longer has the same
    // data window and channels.
    Expected<std::unique_ptr<DeepReader>> reopen() const;

private:
    struct Impl;
    Status read(int index, DeepChunk& chunk, bool samples);
    Status read_image(int index, DeepChunk& chunk, bool samples);
    Status check_read_memory(const DeepChunk& chunk, int read_channels) const;
    DeepReader() = default;
    std::unique_ptr<Impl> m_impl;
    std::string m_path;
    Imath::Box2i m_window;
    bool m_tiled = false;
    std::array<bool, kDeepChannelCount> m_present{};
    std::array<bool, kDeepChannelCount> m_read{};
    uint64_t m_file_sample_bytes = 0; // every channel of the file, one sample each
    int m_rows = 1;
    DeepReaderOptions m_options;
    bool m_can_reopen = false;
};

} // namespace pixent
