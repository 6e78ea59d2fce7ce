#include "sampler/format/deep_reader.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDeepFrameBuffer.h>
#include <OpenEXR/ImfDeepScanLineInputPart.h>
#include <OpenEXR/ImfDeepTiledInputPart.h>
#include <OpenEXR/ImfMultiPartInputFile.h>
#include <OpenEXR/ImfPartType.h>
#include <OpenEXR/ImfStdIO.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfThreading.h>
#include <OpenEXR/ImfTileDescription.h>

#include <algorithm>
#include <cstring>
#include <exception>
#include <filesystem>
#include <stdexcept>

namespace pixent {

namespace {

// OpenEXR's messages sometimes span lines; ours are one line.
std::string one_line(std::string text) {
    std::replace(text.begin(), text.end(), '\n', ' ');
    while (!text.empty() && text.back() == ' ')
        text.pop_back();
    return text;
}

Error file_error(const std::string& path, const std::string& what) {
    return Error{path + ": " + one_line(what)};
}

// OpenEXR 3.1 allocates the size an attribute claims before reading its value, so a
// few hundred bytes can claim 2 GB. Each header is read through once here, the values
// in small pieces, before OpenEXR reads it: a claim past the end of the file throws
// (end of file) without allocating. OpenEXR reads fixed-size types and channel lists
// by their layout, not by the size field, so a size that disagrees with the layout is
// refused too (else the two readings would part ways). Leaves the stream at its start.
int fixed_attribute_size(const std::string& type) {
    static const std::pair<const char*, int> sizes[] = {
        {"box2i", 16},      {"box2f", 16},
        {"compression", 1}, {"lineOrder", 1},
        {"envmap", 1},      {"deepImageState", 1},
        {"int", 4},         {"float", 4},
        {"double", 8},      {"v2i", 8},
        {"v2f", 8},         {"v2d", 16},
        {"v3i", 12},        {"v3f", 12},
        {"v3d", 24},        {"m33f", 36},
        {"m33d", 72},       {"m44f", 64},
        {"m44d", 128},      {"chromaticities", 32},
        {"keycode", 28},    {"timecode", 8},
        {"rational", 8},    {"tiledesc", 9}};
    for (const auto& [name, size] : sizes)
        if (type == name)
            return size;
    return -1;
}

// What the header pass keeps of one part to bound the buffers OpenEXR will allocate.
struct PartLayout {
    bool has_window = false;
    int32_t window[4] = {0, 0, -1, -1}; // min.x, min.y, max.x, max.y
    uint64_t pixel_bytes = 0;           // one pixel of every channel
    uint32_t tile_x = 0, tile_y = 0;    // 0: scanlines
    int compression = 0;
    std::string type;
};

// Scanlines OpenEXR 3.1 decompresses as one block, by compression (ImfCompression.h).
int lines_per_block(int compression) {
    switch (compression) {
    case 3:
    case 5:
        return 16; // ZIP, PXR24
    case 4:
    case 6:
    case 7:
    case 8:
        return 32; // PIZ, B44, B44A, DWAA
    case 9:
        return 256; // DWAB
    default:
        return 1; // NONE, RLE, ZIPS
    }
}

// OpenEXR 3.1 sizes its line, tile and frame buffers in int in places, and allocates
// them when the file is opened, before any pixel is asked for: a 400-byte header can
// make it allocate gigabytes, or an int overflow a negative size. The buffers a part
// implies are bounded here from its header.
void check_part_layout(const PartLayout& part, uint64_t max_memory) {
    if (!part.has_window)
        return; // OpenEXR refuses a header without one
    const int64_t width = int64_t(part.window[2]) - part.window[0] + 1;
    const int64_t height = int64_t(part.window[3]) - part.window[1] + 1;
    if (width <= 0 || height <= 0 || part.pixel_bytes == 0)
        return; // OpenEXR's own checks say what is wrong
    const std::string size = std::to_string(width) + "x" + std::to_string(height);
    constexpr uint64_t kIntMax = 0x7fffffff;
    const uint64_t row_bytes = uint64_t(width) * part.pixel_bytes;
    const bool deep = part.type.rfind("deep", 0) == 0;
    const uint64_t block_rows =
        part.tile_y
            ? part.tile_y
            : uint64_t(std::min<int64_t>(lines_per_block(part.compression), height));
    if (row_bytes > kIntMax / 4 || block_rows * row_bytes > kIntMax)
        throw std::runtime_error("data window of " + size +
                                 " pixels: its rows are beyond what OpenEXR can read");
    if (part.tile_x && uint64_t(part.tile_x) * part.tile_y * part.pixel_bytes > kIntMax)
        throw std::runtime_error("tiles of " + std::to_string(part.tile_x) + "x" +
                                 std::to_string(part.tile_y) +
                                 " pixels are beyond what OpenEXR can read");
    if (!max_memory)
        return;
    // A flat part is read whole; a deep one block by block, with a count per pixel.
    const uint64_t needed = deep ? block_rows * uint64_t(width) * 8
                                 : row_bytes * uint64_t(height) + block_rows * row_bytes;
    if (needed > max_memory)
        throw std::runtime_error("data window of " + size +
                                 " pixels needs more memory than the limit allows");
}

void check_header_sizes(Imf::IStream& in, uint64_t max_memory) {
    char start[8];
    int32_t magic = 0, version = 0;
    try {
        in.read(start, 8);
        std::memcpy(&magic, start, 4);
        std::memcpy(&version, start + 4, 4);
    } catch (const std::exception&) {
        // shorter than OpenEXR's magic number and version
    }
    if (magic != 20000630)
        throw std::runtime_error("not an OpenEXR file");
    const bool multipart = version & 0x1000;
    // A single-part file says in its version field whether it is tiled or deep.
    const bool single_tiled = !multipart && (version & 0x200);
    const bool single_deep = !multipart && (version & 0x800);
    auto read_name = [&](size_t& used) {
        std::string name;
        for (char c = 0;;) {
            in.read(&c, 1);
            ++used;
            if (c == '\0')
                return name;
            if (name.size() >= 255)
                throw std::runtime_error("header: name too long");
            name += c;
        }
    };
    auto read_int = [&] {
        char bytes[4];
        in.read(bytes, 4);
        int32_t v;
        std::memcpy(&v, bytes, 4);
        return v;
    };
    std::vector<char> skip(1 << 16);
    auto skip_bytes = [&](int64_t left) {
        while (left > 0) {
            const int n = int(std::min<int64_t>(left, int64_t(skip.size())));
            in.read(skip.data(), n);
            left -= n;
        }
    };
    for (;;) {
        bool empty = true;
        PartLayout part;
        if (single_deep)
            part.type = single_tiled ? "deeptile" : "deepscanline";
        size_t unused = 0;
        for (std::string name = read_name(unused); !name.empty();
             name = read_name(unused)) {
            empty = false;
            const std::string type = read_name(unused);
            const int32_t size = read_int();
            auto bad = [&](const std::string& what) {
                return std::runtime_error("header: attribute " + name + " (" + type +
                                          ") " + what);
            };
            if (size < 0)
                throw bad("has a negative size");
            const int fixed = fixed_attribute_size(type);
            if (fixed >= 0 && size != fixed)
                throw bad("has " + std::to_string(size) + " bytes, not " +
                          std::to_string(fixed));
            if (type == "chlist") {
                // name, pixel type, pLinear and 3 reserved bytes, x and y sampling. A
                // pixel type other than UINT, HALF, FLOAT stops OpenImageIO 2.4 with an
                // assertion, so it is refused here.
                size_t used = 0;
                for (std::string channel = read_name(used); !channel.empty();
                     channel = read_name(used)) {
                    const int32_t pixel_type = read_int();
                    if (pixel_type < 0 || pixel_type > 2)
                        throw bad("channel " + channel + " has the unknown pixel type " +
                                  std::to_string(pixel_type));
                    if (name == "channels")
                        part.pixel_bytes += pixel_type == 1 ? 2 : 4;
                    skip_bytes(12);
                    used += 16;
                }
                if (used != size_t(size))
                    throw bad("has " + std::to_string(size) + " bytes, its channels " +
                              std::to_string(used));
            } else if (type == "preview") {
                // width and height, then 4 bytes a pixel; compared without overflow
                const uint64_t w = uint32_t(read_int()), h = uint32_t(read_int());
                if (size < 8 || w * h != (uint64_t(size) - 8) / 4 ||
                    (uint64_t(size) - 8) % 4)
                    throw bad("has " + std::to_string(size) + " bytes for a " +
                              std::to_string(w) + "x" + std::to_string(h) + " preview");
                skip_bytes(4 * w * h);
            } else if (name == "dataWindow" && type == "box2i") {
                for (int32_t& v : part.window)
                    v = read_int();
                part.has_window = true;
            } else if (name == "tiles" && type == "tiledesc") {
                part.tile_x = uint32_t(read_int());
                part.tile_y = uint32_t(read_int());
                skip_bytes(1);
            } else if (name == "compression" && type == "compression") {
                char c = 0;
                in.read(&c, 1);
                part.compression = static_cast<unsigned char>(c);
            } else if (name == "type" && type == "string" && size <= 255) {
                std::string value(size_t(size), '\0');
                if (size > 0)
                    in.read(value.data(), size);
                part.type = value;
            } else {
                skip_bytes(size);
            }
        }
        if (!single_tiled && part.type != "tiledimage" && part.type != "deeptile")
            part.tile_x = part.tile_y = 0;
        check_part_layout(part, max_memory);
        if (!multipart || empty)
            break;
    }
    in.seekg(0);
}

// Pixels per chunk to aim for: big enough to keep OpenEXR's threads busy, small
// enough that memory follows the width.
constexpr int64_t kChunkPixels = 1 << 16;

} // namespace

Status check_exr_headers(const std::string& path, uint64_t max_memory) {
    std::unique_ptr<Imf::StdIFStream> in;
    try {
        in = std::make_unique<Imf::StdIFStream>(path.c_str());
    } catch (const std::exception&) {
        return {}; // cannot be opened: the reader says why
    }
    try {
        check_header_sizes(*in, max_memory);
    } catch (const std::exception& e) {
        return file_error(path, e.what());
    }
    return {};
}

struct DeepReader::Impl {
    std::shared_ptr<const DeepImage> image; // when reading from memory
    std::unique_ptr<Imf::IStream> stream;   // outlives the file reading it
    std::unique_ptr<Imf::MultiPartInputFile> file;
    std::unique_ptr<Imf::DeepScanLineInputPart> scanline;
    std::unique_ptr<Imf::DeepTiledInputPart> tiled;
    std::vector<unsigned int> counts;
    std::array<std::vector<float*>, kDeepChannelCount> pointers;
};

DeepReader::~DeepReader() = default;

const Imf::Header& DeepReader::header() const {
    if (m_impl->image)
        return m_impl->image->header;
    return m_impl->file->header(m_options.part);
}

Expected<std::unique_ptr<DeepReader>> DeepReader::open(const std::string& path,
                                                       const DeepReaderOptions& options) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
        return file_error(path, "no such file");
    if (std::filesystem::is_directory(path, ec))
        return file_error(path, "is a directory");
    std::unique_ptr<Imf::IStream> stream;
    try {
        stream = std::make_unique<Imf::StdIFStream>(path.c_str());
    } catch (const std::exception& e) {
        return file_error(path, e.what());
    }
    auto reader = open(std::move(stream), path, options);
    if (reader)
        (*reader)->m_can_reopen = true;
    return reader;
}

Expected<std::unique_ptr<DeepReader>> DeepReader::reopen() const {
    if (!m_can_reopen)
        return file_error(m_path, "read from a stream: cannot be opened again");
    if (m_impl->image)
        return open(m_impl->image, m_path, m_options);
    auto again = open(m_path, m_options);
    if (!again)
        return again;
    const DeepReader& other = **again;
    if (other.m_window != m_window || other.m_present != m_present ||
        other.m_tiled != m_tiled || other.m_rows != m_rows)
        return file_error(m_path, "changed while it was being read");
    return again;
}

Expected<std::unique_ptr<DeepReader>>
DeepReader::open(std::unique_ptr<Imf::IStream> stream, const std::string& path,
                 const DeepReaderOptions& options) {
    std::unique_ptr<DeepReader> reader(new DeepReader);
    reader->m_path = path;
    reader->m_impl = std::make_unique<Impl>();
    reader->m_options = options;
    Impl& impl = *reader->m_impl;
    impl.stream = std::move(stream);
    try {
        check_header_sizes(*impl.stream, options.max_memory);
        impl.file = std::make_unique<Imf::MultiPartInputFile>(*impl.stream,
                                                              Imf::globalThreadCount());
        const int part = options.part;
        if (part < 0 || part >= impl.file->parts())
            return file_error(path, "no part " + std::to_string(part) +
                                        " (the file has " +
                                        std::to_string(impl.file->parts()) + ")");
        const Imf::Header& header = impl.file->header(part);
        const std::string type = header.hasType() ? header.type() : std::string();
        if (type != Imf::DEEPSCANLINE && type != Imf::DEEPTILE)
            return file_error(path, part == 0 ? "not a deep OpenEXR file (a flat image)"
                                              : "part " + std::to_string(part) +
                                                    " is not deep (a flat image)");
        reader->m_window = header.dataWindow();
        const Imath::Box2i& w = reader->m_window;
        if (w.max.x < w.min.x || w.max.y < w.min.y)
            return file_error(path, "empty data window");

        const int64_t width = int64_t(w.max.x) - w.min.x + 1;
        const int64_t height = int64_t(w.max.y) - w.min.y + 1;
        // The per-pixel tables that follow the image: spp, the criterion, a sample
        // count and an offset per pixel of a chunk.
        const uint64_t per_pixel_bytes = 8;
        if (options.max_memory &&
            uint64_t(width) * uint64_t(height) > options.max_memory / per_pixel_bytes)
            return file_error(path,
                              "data window of " + std::to_string(width) + "x" +
                                  std::to_string(height) +
                                  " pixels needs more memory than the limit allows");

        const Imf::ChannelList& channels = header.channels();
        for (int c = 0; c < kDeepChannelCount; ++c) {
            reader->m_present[c] =
                channels.findChannel(kDeepChannels[size_t(c)].name) != nullptr;
            reader->m_read[c] = reader->m_present[c] && options.wanted[c];
        }
        for (auto c = channels.begin(); c != channels.end(); ++c)
            reader->m_file_sample_bytes += c.channel().type == Imf::HALF ? 2 : 4;

        int block = 1;
        if (type == Imf::DEEPTILE) {
            reader->m_tiled = true;
            impl.tiled = std::make_unique<Imf::DeepTiledInputPart>(*impl.file, part);
            block = int(impl.tiled->tileYSize());
        } else {
            impl.scanline =
                std::make_unique<Imf::DeepScanLineInputPart>(*impl.file, part);
            // Scanlines per compressed block of the deep compressions (ZIP: 16).
            block =
                impl.scanline->header().compression() == Imf::ZIP_COMPRESSION ? 16 : 1;
        }
        block = std::max(block, 1);
        int rows = options.rows_per_chunk;
        if (rows <= 0) {
            const int64_t want = std::max<int64_t>(1, kChunkPixels / width);
            rows = int(std::min<int64_t>((want + block - 1) / block * block, height));
            rows = std::max(rows, 1);
        }
        if (reader->m_tiled)
            rows = std::max(block, rows / block * block);
        reader->m_rows = rows;
    } catch (const std::exception& e) {
        return file_error(path, e.what());
    }
    return reader;
}

Expected<std::unique_ptr<DeepReader>>
DeepReader::open(std::shared_ptr<const DeepImage> image, const std::string& path,
                 const DeepReaderOptions& options) {
    const Imath::Box2i& w = image->header.dataWindow();
    const int height = w.max.y - w.min.y + 1;
    if (w.max.x < w.min.x || height <= 0 || image->rows_per_chunk <= 0 ||
        image->chunks.size() !=
            size_t((height + image->rows_per_chunk - 1) / image->rows_per_chunk))
        return file_error(path, "incomplete image in memory");
    if (options.rows_per_chunk > 0 && options.rows_per_chunk != image->rows_per_chunk)
        return file_error(path,
                          "held in chunks of " + std::to_string(image->rows_per_chunk) +
                              " rows, not " + std::to_string(options.rows_per_chunk));
    std::unique_ptr<DeepReader> reader(new DeepReader);
    reader->m_path = path;
    reader->m_impl = std::make_unique<Impl>();
    reader->m_impl->image = std::move(image);
    reader->m_options = options;
    reader->m_window = w;
    reader->m_rows = reader->m_impl->image->rows_per_chunk;
    reader->m_can_reopen = true;
    const Imf::ChannelList& channels = reader->m_impl->image->header.channels();
    for (int c = 0; c < kDeepChannelCount; ++c) {
        reader->m_present[c] =
            channels.findChannel(kDeepChannels[size_t(c)].name) != nullptr;
        reader->m_read[c] = reader->m_present[c] && options.wanted[c];
    }
    return reader;
}

void DeepImage::share_out(int readers) const {
    m_readers = std::make_unique<std::atomic<int>[]>(chunks.size());
    for (size_t k = 0; k < chunks.size(); ++k)
        m_readers[k].store(readers, std::memory_order_relaxed);
}

void DeepImage::release(int index) const {
    if (!m_readers || index < 0 || size_t(index) >= chunks.size())
        return;
    // The last reader frees the rays; the others' reads of them happen before
    if (m_readers[size_t(index)].fetch_sub(1, std::memory_order_acq_rel) != 1)
        return;
    // Held as a non-const image (DeepWriter::keep_in); only its chunks' storage goes
    DeepChunk& chunk = const_cast<DeepChunk&>(chunks[size_t(index)]);
    // (`= {}` would keep the storage: it assigns an empty initializer list)
    std::vector<uint64_t>().swap(chunk.offsets);
    for (std::vector<float>& channel : chunk.channels)
        std::vector<float>().swap(channel);
}

bool DeepImage::released(int index) const {
    return m_readers && index >= 0 && size_t(index) < chunks.size() &&
           m_readers[size_t(index)].load(std::memory_order_acquire) <= 0;
}

const DeepChunk* DeepReader::held_chunk(int index) const {
    const auto& image = m_impl->image;
    if (!image || index < 0 || size_t(index) >= image->chunks.size() ||
        image->released(index))
        return nullptr;
    return &image->chunks[size_t(index)];
}

void DeepReader::release_held(int index) const {
    if (m_impl->image)
        m_impl->image->release(index);
}

Status DeepReader::read_image(int index, DeepChunk& chunk, bool samples) {
    const DeepImage& image = *m_impl->image;
    if (index < 0 || size_t(index) >= image.chunks.size())
        return file_error(m_path, "chunk " + std::to_string(index) + " out of range");
    if (image.released(index))
        return file_error(m_path, "chunk " + std::to_string(index) +
                                      " read again after its rays were freed");
    const DeepChunk& held = image.chunks[size_t(index)];
    chunk.y_begin = held.y_begin;
    chunk.y_end = held.y_end;
    chunk.x_min = held.x_min;
    chunk.width = held.width;
    chunk.offsets = held.offsets;
    for (int c = 0; c < kDeepChannelCount; ++c) {
        if (samples && m_read[c])
            chunk.channels[c] = held.channels[c];
        else
            chunk.channels[c].clear();
    }
    return {};
}

Status DeepReader::read_chunk(int index, DeepChunk& chunk) {
    return read(index, chunk, true);
}

Status DeepReader::read_chunk_counts(int index, DeepChunk& chunk) {
    return read(index, chunk, false);
}

void DeepReader::count_reads(uint64_t bytes_per_ray, int chunks_at_once) {
    m_options.bytes_per_ray = bytes_per_ray;
    m_options.chunks_at_once = std::max(chunks_at_once, 1);
}

// Refuse a read that would not fit before allocating its buffers.
Status DeepReader::check_read_memory(const DeepChunk& chunk, int read_channels) const {
    if (!m_options.max_memory)
        return {};
    size_t largest = 0;
    for (size_t p = 0; p < chunk.pixel_count(); ++p)
        if (chunk.offsets[p + 1] - chunk.offsets[p] >
            chunk.offsets[largest + 1] - chunk.offsets[largest])
            largest = p;
    const uint64_t most =
        chunk.pixel_count() ? chunk.offsets[largest + 1] - chunk.offsets[largest] : 0;
    // Saturated at 2^64 - 1: a sum that does not fit is over any limit
    const auto mul = [](uint64_t a, uint64_t b) {
        uint64_t r = 0;
        return __builtin_mul_overflow(a, b, &r) ? UINT64_MAX : r;
    };
    const auto add = [](uint64_t a, uint64_t b) {
        uint64_t r = 0;
        return __builtin_add_overflow(a, b, &r) ? UINT64_MAX : r;
    };
    const uint64_t one =
        add(mul(chunk.sample_count(),
                uint64_t(read_channels) * sizeof(float) + m_file_sample_bytes),
            mul(most, m_options.bytes_per_ray));
    const int at_once = std::max(m_options.chunks_at_once, 1);
    const uint64_t all = mul(one, uint64_t(at_once));
    if (all <= m_options.max_memory)
        return {};
    const auto text = [](uint64_t v) {
        return v == UINT64_MAX ? std::string("more than 2^64") : std::to_string(v);
    };
    const int x = chunk.x_min + int(largest % size_t(chunk.width));
    const int y = chunk.y_begin + int(largest / size_t(chunk.width));
    std::string rows = chunk.y_end - chunk.y_begin == 1
                           ? "row " + std::to_string(chunk.y_begin)
                           : "rows " + std::to_string(chunk.y_begin) + "-" +
                                 std::to_string(chunk.y_end - 1);
    std::string message = rows + " need " + text(one) + " bytes to read (pixel (" +
                          std::to_string(x) + ", " + std::to_string(y) + ") holds " +
                          std::to_string(most) + " samples)";
    if (at_once > 1)
        message += ", " + std::to_string(at_once) + " chunks read at once";
    message += ": more than the memory limit of " + std::to_string(m_options.max_memory) +
               " bytes; " + m_options.limit_name + " of at least " + text(all) +
               " would read it";
    return file_error(m_path, message);
}

Status DeepReader::read(int index, DeepChunk& chunk, bool samples) {
    Impl& impl = *m_impl;
    if (impl.image)
        return read_image(index, chunk, samples);
    const int width = this->width();
    const int y0 = m_window.min.y + index * m_rows;
    const int y1 = std::min(y0 + m_rows, m_window.max.y + 1);
    if (index < 0 || y0 > m_window.max.y)
        return file_error(m_path, "chunk " + std::to_string(index) + " out of range");
    const size_t rows = size_t(y1 - y0);
    const size_t pixels = rows * size_t(width);

    chunk.y_begin = y0;
    chunk.y_end = y1;
    chunk.x_min = m_window.min.x;
    chunk.width = width;
    try {
        // The slices address pixel (x, y) at base + x * xstride + y * ystride, so the
        // base pointers are offset by the chunk's origin.
        const ptrdiff_t origin = ptrdiff_t(m_window.min.x) + ptrdiff_t(y0) * width;
        impl.counts.assign(pixels, 0);
        Imf::DeepFrameBuffer fb;
        fb.insertSampleCountSlice(
            Imf::Slice(Imf::UINT, reinterpret_cast<char*>(impl.counts.data() - origin),
                       sizeof(unsigned int), sizeof(unsigned int) * size_t(width)));
        for (int c = 0; c < kDeepChannelCount; ++c) {
            if (!m_read[c] || !samples)
                continue;
            impl.pointers[c].assign(pixels, nullptr);
            fb.insert(kDeepChannels[size_t(c)].name,
                      Imf::DeepSlice(
                          Imf::FLOAT,
                          reinterpret_cast<char*>(impl.pointers[c].data() - origin),
                          sizeof(float*), sizeof(float*) * size_t(width), sizeof(float)));
        }

        int tx1 = 0, ty = 0;
        if (m_tiled) {
            impl.tiled->setFrameBuffer(fb);
            tx1 = impl.tiled->numXTiles(0) - 1;
            ty = (y0 - m_window.min.y) / int(impl.tiled->tileYSize());
            const int ty1 = (y1 - 1 - m_window.min.y) / int(impl.tiled->tileYSize());
            impl.tiled->readPixelSampleCounts(0, tx1, ty, ty1);
        } else {
            impl.scanline->setFrameBuffer(fb);
            impl.scanline->readPixelSampleCounts(y0, y1 - 1);
        }

        // Refuse a sample table that would not fit before allocating it.
        chunk.offsets.resize(pixels + 1);
        uint64_t total = 0;
        for (size_t p = 0; p < pixels; ++p) {
            chunk.offsets[p] = total;
            total += impl.counts[p];
        }
        chunk.offsets[pixels] = total;
        int read_channels = 0;
        for (int c = 0; c < kDeepChannelCount; ++c)
            read_channels += m_read[c];
        if (!samples) {
            for (auto& channel : chunk.channels)
                channel.clear();
            return {};
        }
        if (Status s = check_read_memory(chunk, read_channels); !s)
            return s;

        for (int c = 0; c < kDeepChannelCount; ++c) {
            if (!m_read[c]) {
                chunk.channels[c].clear();
                continue;
            }
            chunk.channels[c].resize(total);
            float* data = chunk.channels[c].data();
            for (size_t p = 0; p < pixels; ++p)
                impl.pointers[c][p] = data + chunk.offsets[p];
        }
        if (m_tiled) {
            const int ty1 = (y1 - 1 - m_window.min.y) / int(impl.tiled->tileYSize());
            impl.tiled->readTiles(0, tx1, ty, ty1);
        } else {
            impl.scanline->readPixels(y0, y1 - 1);
        }
    } catch (const std::exception& e) {
        return file_error(m_path, e.what());
    }
    return {};
}

// The parts of a file (docs/file-formats.md section 2)

Expected<std::vector<ExrPart>> list_exr_parts(const std::string& path) {
    if (Status s = check_exr_headers(path); !s)
        return Error{s.error()};
    try {
        Imf::StdIFStream stream(path.c_str());
        Imf::MultiPartInputFile file(stream, 1);
        std::vector<ExrPart> parts;
        for (int i = 0; i < file.parts(); ++i) {
            const Imf::Header& h = file.header(i);
            ExrPart part;
            part.index = i;
            part.name = h.hasName() ? h.name() : std::string();
            part.view = h.hasView() ? h.view() : std::string();
            const std::string type = h.hasType() ? h.type() : std::string();
            part.deep = type == Imf::DEEPSCANLINE || type == Imf::DEEPTILE;
            parts.push_back(std::move(part));
        }
        return parts;
    } catch (const std::exception& e) {
        return file_error(path, e.what());
    }
}

Expected<int> find_exr_part(const std::vector<ExrPart>& parts, const std::string& spec,
                            const std::string& path) {
    for (const ExrPart& part : parts)
        if (part.name == spec)
            return part.index;
    if (!spec.empty() && spec.find_first_not_of("0123456789") == std::string::npos &&
        spec.size() < 10) {
        const int index = std::stoi(spec);
        if (index < int(parts.size()))
            return index;
    }
    // A view's name, where one part alone holds that view
    int viewed = -1, views = 0;
    for (const ExrPart& part : parts)
        if (part.view == spec) {
            viewed = part.index;
            ++views;
        }
    if (views == 1)
        return viewed;
    if (views > 1)
        return file_error(path, "view '" + spec + "' is in " + std::to_string(views) +
                                    " parts: give the part's number or name; " +
                                    describe_exr_parts(parts));
    return file_error(path, "no part '" + spec + "'; " + describe_exr_parts(parts));
}

std::string describe_exr_parts(const std::vector<ExrPart>& parts) {
    std::string text =
        std::to_string(parts.size()) + (parts.size() == 1 ? " part:" : " parts:");
    for (const ExrPart& part : parts) {
        text += (part.index ? ", " : " ") + std::to_string(part.index);
        if (!part.name.empty())
            text += " '" + part.name + "'";
        text += " (";
        if (!part.view.empty())
            text += "view " + part.view + ", ";
        text += part.deep ? "deep)" : "flat)";
    }
    return text;
}

void copy_source_attributes(const Imf::Header& from, Imf::Header& to) {
    for (const char* name : kSourceAttributes)
        if (const auto* a = from.findTypedAttribute<Imf::StringAttribute>(name))
            to.insert(name, *a);
}

} // namespace pixent
