#include "tests/fuzz/fuzz_entry.h"

#include "sampler/allocation.h"
#include "sampler/format/deep_reader.h"
#include "sampler/format/spp_map.h"
#include "sampler/maps.h"
#include "tracer/camera.h"
#include "tracer/kernel/integrator.h"
#include "tracer/scene.h"

#include <OpenEXR/ImfThreading.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <unistd.h>

namespace fs = std::filesystem;

namespace pixent::fuzz {

namespace {

// The bytes of one input, served to OpenEXR as a file.
class MemoryStream : public Imf::IStream {
public:
    MemoryStream(const uint8_t* data, size_t size)
        : Imf::IStream("(memory)"), m_bytes(data, data + size) {}

    bool read(char c[], int n) override {
        if (n < 0 || m_pos > m_bytes.size() || uint64_t(n) > m_bytes.size() - m_pos) {
            m_pos = m_bytes.size();
            throw std::runtime_error("unexpected end of file");
        }
        std::memcpy(c, m_bytes.data() + m_pos, size_t(n));
        m_pos += uint64_t(n);
        return m_pos < m_bytes.size();
    }
    uint64_t tellg() override { return m_pos; }
    void seekg(uint64_t pos) override { m_pos = pos; }

private:
    std::vector<uint8_t> m_bytes;
    uint64_t m_pos = 0;
};

// One scratch folder per process, so that parallel fuzzing jobs do not share files.
const fs::path& scratch() {
    static const fs::path dir = [] {
        fs::path d =
            fs::temp_directory_path() / ("pixent-fuzz-" + std::to_string(::getpid()));
        fs::create_directories(d);
        return d;
    }();
    return dir;
}

void write_file(const fs::path& path, const uint8_t* data, size_t size) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
}

// One-time setup: OpenEXR reads on the calling thread, which keeps runs reproducible.
void setup() {
    static const bool done = [] {
        Imf::setGlobalThreadCount(0);
        return true;
    }();
    (void)done;
}

} // namespace

void deep_reader(const uint8_t* data, size_t size) {
    setup();
    DeepReaderOptions options;
    options.max_memory = kMaxMemory;
    auto reader =
        DeepReader::open(std::make_unique<MemoryStream>(data, size), "(memory)", options);
    if (!reader)
        return;
    MapsOptions maps;
    maps.max_memory = kMaxMemory;
    (void)compute_maps(**reader, maps, Criterion::of(int(MapChannel::blend)), {}, {});
}

void spp_map(const uint8_t* data, size_t size) {
    setup();
    const fs::path path = scratch() / "spp.exr";
    write_file(path, data, size);
    (void)read_spp_map(path.string(), kMaxMemory);
    std::error_code ec;
    fs::remove(path, ec);
}

void gltf(const uint8_t* data, size_t size) {
    setup();
    // Relative URIs resolve in an empty folder: the document's own bytes are the input.
    const std::vector<unsigned char> bytes(data, data + size);
    LoadOptions options;
    options.max_memory = kMaxMemory;
    Expected<Scene> scene = load_gltf_from_memory(bytes, scratch().string(), options);
    if (!scene)
        return;
    auto render_scene = RenderScene::create(*scene);
    (void)select_camera(*scene, "", 1.0f);
}

void plugin(const uint8_t* data, size_t size) {
    setup();
    static const bool searchpath = [] {
        OIIO::attribute("plugin_searchpath", PIXENT_FUZZ_PLUGIN_DIR);
        return true;
    }();
    (void)searchpath;
    // A new name each time: the plugin caches maps by path, size and time.
    static unsigned counter = 0;
    const fs::path path = scratch() / ("in" + std::to_string(counter++) + ".exr");
    write_file(path, data, size);
    OIIO::ImageSpec config;
    config.attribute("pixent:max_memory", std::to_string(kMaxMemory));
    auto in = OIIO::ImageInput::open(path.string() + ".pixent", &config);
    if (in) {
        const OIIO::ImageSpec& spec = in->spec();
        if (uint64_t(spec.image_bytes()) <= kMaxMemory) {
            std::vector<float> pixels(size_t(spec.image_pixels()) *
                                      size_t(spec.nchannels));
            (void)in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT,
                                 pixels.data());
        }
        in->close();
    }
    (void)OIIO::geterror();
    std::error_code ec;
    fs::remove(path, ec);
}

} // namespace pixent::fuzz
