#include "tracer/tracer.h"

#include "sampler/format/deep_reader.h"
#include "tracer/camera.h"
#include "tracer/output_file.h"

#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfVecAttribute.h>

#include <filesystem>
#include <future>

namespace fs = std::filesystem;

namespace pixent {

namespace {

constexpr uint32_t kDefaultSeed = 0;
constexpr int kDefaultMaxDepth = 5;

template <typename Attribute>
const Attribute* find(const Imf::Header& header, const char* name) {
    return header.findTypedAttribute<Attribute>(name);
}

std::string rgb_text(const Imath::V3f& c) {
    return std::to_string(c.x) + "," + std::to_string(c.y) + "," + std::to_string(c.z);
}

// The camera's name as pixent:camera records it.
std::string camera_identity(const Scene& scene, const Camera& camera,
                            const std::string& spec) {
    if (!camera.name.empty())
        return camera.name;
    if (!spec.empty())
        return spec;
    return scene.cameras.empty() ? "default" : "0";
}

} // namespace

std::string default_scene() {
    const std::string rel = "cornell-box/cornell-box.gltf";
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) {
        const fs::path installed = exe.parent_path() / ".." / PIXENT_DATA_DIR / rel;
        if (fs::exists(installed, ec))
            return installed.lexically_normal().string();
    }
    return (fs::path(PIXENT_SOURCE_DATA_DIR) / rel).string();
}

std::string scene_identity(const std::string& path) {
    std::error_code ec;
    return fs::absolute(path, ec).lexically_normal().string();
}

Status inherit_from_deep(const std::string& deep_path, TraceSettings& s) {
    DeepReaderOptions options;
    options.wanted.fill(false);
    auto reader = DeepReader::open(deep_path, options);
    if (!reader)
        return Error{reader.error()};
    const DeepReader& r = **reader;
    for (int c = 0; c < kDeepChannelCount; ++c)
        if (!r.has(DeepChannel(c)))
            return Error{deep_path + ": not a pixent ray file: no " +
                         deep_channel_name(DeepChannel(c)) + " channel"};
    const Imath::Box2i w = r.data_window();
    if (w.min.x != 0 || w.min.y != 0)
        return Error{deep_path + ": data window starts at (" + std::to_string(w.min.x) +
                     ", " + std::to_string(w.min.y) +
                     "), not at (0, 0) as pixent-trace writes it"};
    auto differs = [&](const std::string& what, const std::string& given,
                       const std::string& recorded) {
        return Error{deep_path + ": " + what + " " + given + " differs from the " +
                     recorded + " this file was traced with"};
    };
    if ((s.width && s.width != r.width()) || (s.height && s.height != r.height()))
        return differs("resolution",
                       std::to_string(s.width ? s.width : r.width()) + "x" +
                           std::to_string(s.height ? s.height : r.height()),
                       std::to_string(r.width()) + "x" + std::to_string(r.height()));
    s.width = r.width();
    s.height = r.height();

    const Imf::Header& h = r.header();
    const auto* scene = find<Imf::StringAttribute>(h, "pixent:scene");
    const auto* seed = find<Imf::IntAttribute>(h, "pixent:seed");
    const auto* camera = find<Imf::StringAttribute>(h, "pixent:camera");
    if (!scene || !seed || !camera)
        return Error{deep_path +
                     ": not a pixent ray file: no pixent:scene, pixent:seed or "
                     "pixent:camera attribute"};
    if (s.scene.empty())
        s.scene = scene->value();
    else if (scene_identity(s.scene) != scene->value())
        return differs("scene", scene_identity(s.scene), scene->value());
    if (s.seed && *s.seed != uint32_t(seed->value()))
        return differs("seed", std::to_string(*s.seed),
                       std::to_string(uint32_t(seed->value())));
    s.seed = uint32_t(seed->value());
    if (s.camera.empty() && camera->value() != "default")
        s.camera = camera->value();
    if (const auto* depth = find<Imf::IntAttribute>(h, "pixent:max_depth")) {
        if (s.max_depth && *s.max_depth != depth->value())
            return differs("max depth", std::to_string(*s.max_depth),
                           std::to_string(depth->value()));
        s.max_depth = depth->value();
    }
    if (const auto* bg = find<Imf::V3fAttribute>(h, "pixent:background")) {
        if (s.background && *s.background != bg->value())
            return differs("background", rgb_text(*s.background), rgb_text(bg->value()));
        s.background = bg->value();
    }
    return {};
}

Tracer::~Tracer() = default;

Expected<std::unique_ptr<Tracer>> Tracer::create(const TraceSettings& settings) {
    std::unique_ptr<Tracer> t(new Tracer);
    t->m_settings = settings;
    std::error_code ec;
    if (!fs::exists(settings.scene, ec))
        return Error{settings.scene + ": no such file"};
    std::string error;
    LoadOptions load;
    load.max_memory = settings.max_memory;
    Expected<Scene> scene = load_gltf(settings.scene, load);
    if (!scene)
        return Error{settings.scene + ": " + scene.error()};
    t->m_scene = std::move(*scene);

    int width = settings.width, height = settings.height;
    const float wanted = width > 0 && height > 0 ? float(width) / float(height) : 1.0f;
    auto camera = select_camera(t->m_scene, settings.camera, wanted, error);
    if (!camera)
        return Error{settings.scene + ": " + error};
    t->m_camera = *camera;
    t->m_camera_name = camera_identity(t->m_scene, *camera, settings.camera);
    const float aspect = camera->aspect > 0 ? camera->aspect : 1.0f;
    if (width == 0 && height == 0)
        width = 512;
    if (width == 0)
        width = std::max(1, int(std::lround(float(height) * aspect)));
    if (height == 0)
        height = std::max(1, int(std::lround(float(width) / aspect)));
    t->m_settings.width = width;
    t->m_settings.height = height;
    // Per pixel: the flat image's sums and count, the counts kept and asked for.
    constexpr uint64_t pixel_bytes = 3 * sizeof(double) + 3 * sizeof(uint32_t);
    if (settings.max_memory &&
        uint64_t(width) * uint64_t(height) > settings.max_memory / pixel_bytes)
        return Error{settings.scene + ": an image of " + std::to_string(width) + "x" +
                     std::to_string(height) +
                     " pixels needs more memory than the limit allows"};

    t->m_render_scene = RenderScene::create(t->m_scene, error);
    if (!t->m_render_scene)
        return Error{settings.scene + ": " + error};
    if (!settings.background && !t->m_render_scene->has_lights()) {
        t->m_settings.background = Imath::V3f(1.0f);
        t->m_warnings.push_back(settings.scene +
                                ": no lights or emitters; lighting it with a white "
                                "background 1,1,1");
    }
    RenderOptions& o = t->m_options;
    o.width = width;
    o.height = height;
    o.integrator.max_depth = settings.max_depth.value_or(kDefaultMaxDepth);
    o.integrator.background = t->m_settings.background.value_or(Imath::V3f(0.0f));
    o.integrator.seed = settings.seed.value_or(kDefaultSeed);
    o.integrator.specular = settings.specular;
    t->m_settings.max_depth = o.integrator.max_depth;
    t->m_settings.seed = o.integrator.seed;
    t->m_settings.background = o.integrator.background;
    return t;
}

Expected<Tracer::PassStats> Tracer::trace(const Pass& pass,
                                          const Progress& progress) const {
    const int width = m_options.width, height = m_options.height;
    const size_t pixels = size_t(width) * size_t(height);
    RenderOptions options = m_options;
    PassStats stats;

    // The rays already traced, kept from the file being resumed.
    std::unique_ptr<DeepReader> kept;
    std::vector<uint32_t> have(pixels, 0);
    if (!pass.resume.empty()) {
        DeepReaderOptions reader_options;
        reader_options.max_memory = m_settings.max_memory;
        auto reader = DeepReader::open(pass.resume, reader_options);
        if (!reader)
            return Error{reader.error()};
        kept = std::move(*reader);
        const auto* camera = find<Imf::StringAttribute>(kept->header(), "pixent:camera");
        if (!camera || camera->value() != m_camera_name)
            return Error{pass.resume + ": camera '" + m_camera_name +
                         "' differs from the '" +
                         (camera ? camera->value() : std::string()) +
                         "' this file was traced with"};
        if (kept->width() != width || kept->height() != height)
            return Error{pass.resume + ": resolution " + std::to_string(kept->width()) +
                         "x" + std::to_string(kept->height()) + " differs from " +
                         std::to_string(width) + "x" + std::to_string(height)};
        DeepChunk chunk;
        for (int i = 0; i < kept->chunk_count(); ++i) {
            if (Status s = kept->read_chunk_counts(i, chunk); !s)
                return Error{s.error()};
            const size_t first = size_t(chunk.y_begin) * size_t(width);
            for (size_t p = 0; p < chunk.pixel_count(); ++p) {
                have[first + p] = uint32_t(chunk.offsets[p + 1] - chunk.offsets[p]);
                stats.kept += have[first + p];
            }
        }
        options.rows_per_block = kept->rows_per_chunk();
    }
    if (pass.targets) {
        if (pass.targets->size() != pixels)
            return Error{"sample-count map has " + std::to_string(pass.targets->size()) +
                         " pixels, the image " + std::to_string(pixels)};
        for (size_t p = 0; p < pixels; ++p)
            if ((*pass.targets)[p] < have[p])
                return Error{"sample-count map asks for " +
                             std::to_string((*pass.targets)[p]) + " rays at pixel (" +
                             std::to_string(p % width) + ", " +
                             std::to_string(p / width) + "), which already has " +
                             std::to_string(have[p])};
    }
    const RayRequest request = [&](int x, int y) {
        const size_t p = size_t(y) * size_t(width) + size_t(x);
        const uint32_t target = pass.targets ? (*pass.targets)[p] : pass.spp;
        return PixelRays{have[p], target > have[p] ? target - have[p] : 0};
    };

    std::string error;
    std::unique_ptr<DeepWriter> deep;
    if (!pass.deep.empty()) {
        const ViewCamera view(m_camera, width, height);
        DeepFileInfo info;
        info.spp = pass.targets ? 0 : int(pass.spp);
        info.seed = m_options.integrator.seed;
        info.scene = scene_identity(m_settings.scene);
        info.camera = m_camera_name;
        info.max_depth = m_options.integrator.max_depth;
        info.background = m_options.integrator.background;
        info.world_to_camera = view.world_to_camera();
        info.world_to_ndc = view.world_to_ndc();
        deep =
            DeepWriter::create(pass.deep, width, height, info, pass.compression, error);
        if (!deep)
            return Error{pass.deep + ": " + error};
    }

    FlatImage flat(width, height);
    std::string failed_file;
    DeepChunk chunk;
    RowBlock merged;
    const RowSink sink = [&](const RowBlock& block, std::string& err) {
        if (pass.stop && pass.stop->load()) {
            err = "interrupted";
            return false;
        }
        const RowBlock* out = &block;
        if (kept) {
            // Every kept ray first (front to back, as the file holds them), then the new
            // ones, numbered after them so that ties in Z keep the sequence's order.
            const int index = block.y_begin / kept->rows_per_chunk();
            if (Status s = kept->read_chunk(index, chunk); !s) {
                err = s.error();
                failed_file = pass.resume;
                return false;
            }
            merged.y_begin = block.y_begin;
            merged.y_end = block.y_end;
            merged.width = block.width;
            merged.offsets.assign(1, 0);
            merged.samples.clear();
            const auto& c = chunk.channels;
            for (size_t p = 0; p + 1 < block.offsets.size(); ++p) {
                for (uint64_t s = chunk.offsets[p]; s < chunk.offsets[p + 1]; ++s) {
                    RaySample r;
                    const float a = c[int(DeepChannel::A)][s];
                    // The colour is R/A (docs/file-formats.md section 2).
                    const float scale = a > 0 ? a : 1.0f;
                    r.radiance = Imath::V3f(c[int(DeepChannel::R)][s] / scale,
                                            c[int(DeepChannel::G)][s] / scale,
                                            c[int(DeepChannel::B)][s] / scale);
                    r.z = c[int(DeepChannel::Z)][s];
                    r.distance = c[int(DeepChannel::Distance)][s];
                    r.normal =
                        Imath::V3f(c[int(DeepChannel::NX)][s], c[int(DeepChannel::NY)][s],
                                   c[int(DeepChannel::NZ)][s]);
                    r.cos = c[int(DeepChannel::Cos)][s];
                    r.index = uint32_t(s - chunk.offsets[p]);
                    merged.samples.push_back(r);
                }
                merged.samples.insert(merged.samples.end(),
                                      block.samples.begin() + ptrdiff_t(block.offsets[p]),
                                      block.samples.begin() +
                                          ptrdiff_t(block.offsets[p + 1]));
                merged.offsets.push_back(merged.samples.size());
            }
            out = &merged;
        }
        flat.add(*out);
        if (deep && !deep->write(*out, err)) {
            failed_file = pass.deep;
            return false;
        }
        return true;
    };
    const auto render_stats =
        render(*m_render_scene, m_camera, options, request, sink, progress, error);
    if (!render_stats)
        return Error{(failed_file.empty() ? m_settings.scene : failed_file) + ": " +
                     error};
    stats.render = *render_stats;
    stats.traced = render_stats->rays.camera;
    if (pass.stop && pass.stop->load())
        return Error{m_settings.scene + ": interrupted"};
    // The deep file's commit (fsync, rename, fsync of the folder) waits on the disk,
    // and a rename over an old file of 130 MB frees its blocks for 0.1 s: the flat image
    // is encoded meanwhile, and committed after it. A flat image that fails takes the
    // new deep file with it.
    if (deep && !deep->close(error))
        return Error{pass.deep + ": " + error};
    std::string deep_error;
    std::future<bool> deep_committed;
    if (deep)
        deep_committed = std::async(std::launch::async, [&deep, &deep_error] {
            return deep->commit(deep_error);
        });
    std::string flat_tmp;
    if (!pass.image.empty())
        flat_tmp = write_flat_image_uncommitted(pass.image, flat, error);
    if (deep_committed.valid() && !deep_committed.get()) {
        std::error_code ec;
        if (!flat_tmp.empty())
            fs::remove(flat_tmp, ec);
        return Error{pass.deep + ": " + deep_error};
    }
    if (!pass.image.empty() &&
        (flat_tmp.empty() || !commit_file(flat_tmp, pass.image, error))) {
        std::error_code ec;
        if (deep)
            fs::remove(pass.deep, ec);
        return Error{pass.image + ": " + error};
    }
    return stats;
}

} // namespace pixent
