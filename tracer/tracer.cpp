#include "tracer/tracer.h"

#include "sampler/core/output_file.h"
#include "sampler/core/text.h"
#include "sampler/format/deep_rays.h"
#include "sampler/format/deep_reader.h"
#include "sampler/format/spp_map.h"
#include "tracer/camera.h"
#include "tracer/flat_image.h"

#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfVecAttribute.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <sstream>

namespace fs = std::filesystem;

namespace pixent {

namespace {

constexpr uint32_t kDefaultSeed = 0;
constexpr int kDefaultMaxDepth = 5;
// A scene lit only by emitters is warned of when its first pass's mean luminance is
// below this, about 25/255 once sRGB encoded (docs/renderer.md).
constexpr double kDarkLuminance = 0.01;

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
    // A region's file: its data window inside the full frame, the display window
    const Imath::Box2i w = r.data_window();
    const Imath::Box2i full = r.header().displayWindow();
    const bool region = w != full;
    if (full.min.x != 0 || full.min.y != 0 || w.min.x < 0 || w.min.y < 0 ||
        w.max.x > full.max.x || w.max.y > full.max.y)
        return Error{deep_path + ": data window starts at (" + std::to_string(w.min.x) +
                     ", " + std::to_string(w.min.y) +
                     "), not at (0, 0) or inside the display window as pixent-trace "
                     "writes it"};
    const int full_width = region ? full.max.x + 1 : r.width();
    const int full_height = region ? full.max.y + 1 : r.height();
    auto differs = [&](const std::string& what, const std::string& given,
                       const std::string& recorded) {
        return Error{deep_path + ": " + what + " " + given + " differs from the " +
                     recorded + " this file was traced with"};
    };
    if ((s.width && s.width != full_width) || (s.height && s.height != full_height))
        return differs("resolution",
                       std::to_string(s.width ? s.width : full_width) + "x" +
                           std::to_string(s.height ? s.height : full_height),
                       std::to_string(full_width) + "x" + std::to_string(full_height));
    s.width = full_width;
    s.height = full_height;

    const Imf::Header& h = r.header();
    const auto* scene = find<Imf::StringAttribute>(h, deep_attribute::kScene);
    const auto* seed = find<Imf::IntAttribute>(h, deep_attribute::kSeed);
    const auto* camera = find<Imf::StringAttribute>(h, deep_attribute::kCamera);
    if (!scene || !seed || !camera)
        return Error{deep_path + ": not a pixent ray file: no " + deep_attribute::kScene +
                     ", " + deep_attribute::kSeed + " or " + deep_attribute::kCamera +
                     " attribute"};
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
    if (const auto* depth = find<Imf::IntAttribute>(h, deep_attribute::kMaxDepth)) {
        if (s.max_depth && *s.max_depth != depth->value())
            return differs("max depth", std::to_string(*s.max_depth),
                           std::to_string(depth->value()));
        s.max_depth = depth->value();
    }
    if (const auto* bg = find<Imf::V3fAttribute>(h, deep_attribute::kBackground)) {
        if (s.background && *s.background != bg->value())
            return differs("background", rgb_text(*s.background), rgb_text(bg->value()));
        s.background = bg->value();
    }
    return {};
}

std::string region_text(const Imath::Box2i& w) {
    return std::to_string(w.min.x) + "," + std::to_string(w.min.y) + "," +
           std::to_string(w.max.x) + "," + std::to_string(w.max.y);
}

Expected<Imath::Box2i> parse_region(const std::string& text) {
    // Four integers, each the whole of its text, as cli's numbers: no sign, no space.
    const std::vector<std::string_view> parts = split(text, ',');
    int v[4] = {-1, -1, -1, -1};
    bool read = parts.size() == 4;
    for (size_t k = 0; read && k < 4; ++k) {
        const std::string_view p = parts[k];
        const auto [ptr, ec] = std::from_chars(p.data(), p.data() + p.size(), v[k]);
        read =
            !p.empty() && p[0] != '-' && ec == std::errc() && ptr == p.data() + p.size();
    }
    if (!read || v[2] < v[0] || v[3] < v[1])
        return Error{"a region is X0,Y0,X1,Y1 with 0 <= X0 <= X1 and 0 <= Y0 <= Y1 "
                     "(inclusive), not '" +
                     text + "'"};
    return Imath::Box2i(Imath::V2i(v[0], v[1]), Imath::V2i(v[2], v[3]));
}

Tracer::~Tracer() = default;

Expected<std::unique_ptr<Tracer>> Tracer::create(const TraceSettings& settings) {
    std::unique_ptr<Tracer> t(new Tracer);
    t->m_settings = settings;
    std::error_code ec;
    if (!fs::exists(settings.scene, ec))
        return Error{settings.scene + ": no such file"};
    std::string error; // the glTF loader's
    LoadOptions load;
    load.max_memory = settings.max_memory;
    Expected<Scene> scene = load_gltf(settings.scene, load);
    if (!scene)
        return Error{settings.scene + ": " + scene.error()};
    t->m_scene = std::move(*scene);
    for (const std::string& w : t->m_scene.warnings)
        t->m_warnings.push_back(settings.scene + ": " + w);

    int width = settings.width, height = settings.height;
    const float wanted = width > 0 && height > 0 ? float(width) / float(height) : 1.0f;
    auto camera = select_camera(t->m_scene, settings.camera, wanted);
    if (!camera)
        return Error{settings.scene + ": " + camera.error()};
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
    // Per pixel: the flat image's sums and counts, the counts kept and asked for.
    constexpr uint64_t pixel_bytes = 10 * sizeof(double) + 4 * sizeof(uint32_t);
    if (settings.max_memory &&
        uint64_t(width) * uint64_t(height) > settings.max_memory / pixel_bytes)
        return Error{settings.scene + ": an image of " + std::to_string(width) + "x" +
                     std::to_string(height) + " pixels needs " +
                     memory_text(uint64_t(width) * uint64_t(height) * pixel_bytes) +
                     ", more than --max-memory " + memory_text(settings.max_memory) +
                     " allows"};

    auto render_scene = RenderScene::create(t->m_scene, settings.max_memory);
    if (!render_scene)
        return Error{settings.scene + ": " + render_scene.error()};
    t->m_render_scene = std::move(*render_scene);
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

    t->m_emitters_only = !settings.background &&
                         t->m_render_scene->scene().lights.empty() &&
                         t->m_render_scene->emissive_triangles() > 0;
    return t;
}

namespace {

// The rays already traced, kept from the file being resumed: its reader, and each
// pixel's count.
struct Resumed {
    std::optional<DeepRayReader> reader;
    std::vector<uint32_t> have;
    uint64_t kept = 0;
};

Expected<Resumed> read_resumed(const Tracer::Pass& pass, uint64_t max_memory,
                               const std::string& camera_name, const Imath::Box2i& window,
                               int full_width, int full_height, int rows) {
    const int width = window.max.x - window.min.x + 1;
    const int height = window.max.y - window.min.y + 1;
    Resumed resumed;
    resumed.have.assign(size_t(width) * size_t(height), 0);
    const std::string& path = pass.resume;
    if (path.empty() && !pass.resume_rays)
        return resumed;
    auto reader = pass.resume_rays ? DeepRayReader::open(pass.resume_rays, path)
                                   : DeepRayReader::open(path, max_memory, rows);
    if (!reader)
        return Error{reader.error()};
    const auto* camera =
        find<Imf::StringAttribute>(reader->header(), deep_attribute::kCamera);
    if (!camera || camera->value() != camera_name)
        return Error{path + ": camera '" + camera_name + "' differs from the '" +
                     (camera ? camera->value() : std::string()) +
                     "' this file was traced with"};
    const Imath::Box2i& display = reader->header().displayWindow();
    if (display.max.x + 1 != full_width || display.max.y + 1 != full_height)
        return Error{path + ": resolution " + std::to_string(display.max.x + 1) + "x" +
                     std::to_string(display.max.y + 1) + " differs from " +
                     std::to_string(full_width) + "x" + std::to_string(full_height)};
    if (reader->header().dataWindow() != window)
        return Error{path + ": holds the region " +
                     region_text(reader->header().dataWindow()) + ", not " +
                     region_text(window)};
    auto have = reader->read_counts();
    if (!have)
        return Error{have.error()};
    resumed.have = std::move(*have);
    for (uint32_t n : resumed.have)
        resumed.kept += n;
    resumed.reader.emplace(std::move(*reader));
    return resumed;
}

// Each pixel's new rays: from the ones it has to the map's count, or the uniform one.
Expected<RayRequest> pixel_requests(const Tracer::Pass& pass,
                                    const std::vector<uint32_t>& have, int width) {
    const size_t pixels = have.size();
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
    const std::vector<uint32_t>* targets = pass.targets;
    const uint32_t spp = pass.spp;
    return RayRequest([&have, targets, spp, width](int x, int y) {
        const size_t p = size_t(y) * size_t(width) + size_t(x);
        const uint32_t target = targets ? (*targets)[p] : spp;
        return PixelRays{have[p], target > have[p] ? target - have[p] : 0};
    });
}

// Refuses, before any file is opened, a pass whose largest block of rows holds more
// rays than the memory limit allows for the blocks in flight at once. A ray costs its
// traced sample, and with a resumed file its read and merged copies, with a deep file
// the writer's channels (docs/hardening.md#memory-limit).
Status check_block_memory(const Tracer::Pass& pass, const RenderOptions& options,
                          const RayRequest& request, bool resumed, uint64_t max_memory,
                          const std::string& scene) {
    if (max_memory == 0)
        return {};
    constexpr uint64_t channels = kDeepChannelCount * sizeof(float);
    const uint64_t ray_bytes =
        sizeof(RaySample) + (resumed ? sizeof(RaySample) + channels : 0) +
        (pass.deep.empty() && !pass.keep_rays && !pass.sums ? 0 : channels);
    const Imath::Box2i window = render_window(options);
    const int width = window.max.x - window.min.x + 1;
    const int height = window.max.y - window.min.y + 1;
    const int rows = block_rows(options);
    const uint64_t limit = max_memory / ray_bytes / uint64_t(blocks_in_flight());
    for (int y0 = 0; y0 < height; y0 += rows) {
        const int y1 = std::min(height, y0 + rows);
        uint64_t rays = 0;
        for (int y = y0; y < y1; ++y)
            for (int x = 0; x < width; ++x) {
                const PixelRays r = request(x, y);
                rays += uint64_t(r.first) + r.count;
            }
        if (rays > limit)
            return Error{(pass.targets ? std::string("sample-count map")
                                       : scene + ": --spp " + std::to_string(pass.spp)) +
                         " asks for " + std::to_string(rays) + " rays in rows " +
                         std::to_string(window.min.y + y0) + " to " +
                         std::to_string(window.min.y + y1 - 1) +
                         ", more than the memory limit allows (--max-memory)"};
    }
    return {};
}

// Every kept ray of each pixel first (front to back, as the file holds them), then the
// new ones, numbered after them so that ties in Z keep the sequence's order.
void merge_rows(const RowBlock& kept, const RowBlock& traced, RowBlock& merged) {
    merged.y_begin = traced.y_begin;
    merged.y_end = traced.y_end;
    merged.width = traced.width;
    merged.offsets.assign(1, 0);
    merged.offsets.reserve(traced.offsets.size());
    merged.samples.clear();
    merged.samples.reserve(kept.samples.size() + traced.samples.size());
    auto append = [&merged](const RowBlock& b, size_t p) {
        merged.samples.insert(merged.samples.end(),
                              b.samples.begin() + ptrdiff_t(b.offsets[p]),
                              b.samples.begin() + ptrdiff_t(b.offsets[p + 1]));
    };
    for (size_t p = 0; p + 1 < traced.offsets.size(); ++p) {
        append(kept, p);
        append(traced, p);
        merged.offsets.push_back(merged.samples.size());
    }
}

// What the render's blocks go to: merged with the kept rays, into the flat image and
// the deep file.
class PassSink {
public:
    PassSink(const Tracer::Pass& pass, const std::string& scene, DeepRayReader* kept,
             FlatImage& flat, DeepWriter* deep)
        : m_pass(pass), m_scene(scene), m_kept(kept), m_flat(flat), m_deep(deep) {}

    Status operator()(const RowBlock& block) {
        if (m_pass.stop && m_pass.stop->load())
            return Error{m_scene + ": interrupted"};
        if (!m_kept) {
            m_flat.add(block);
            return m_deep ? m_deep->write(block) : Status();
        }
        if (Status s =
                m_kept->read_rows(block.y_begin / m_kept->rows_per_chunk(), m_kept_rows);
            !s)
            return s;
        if (!m_deep) {
            // The flat image alone: each pixel's kept rays, then its new ones, summed
            // in the order of the merge without making it (the kept rows counted in
            // the window, as the block's are)
            m_kept_rows.y_begin = block.y_begin;
            m_kept_rows.y_end = block.y_end;
            m_flat.add(m_kept_rows);
            m_flat.add(block);
            return {};
        }
        merge_rows(m_kept_rows, block, m_merged);
        m_flat.add(m_merged);
        return m_deep->write(m_merged);
    }

private:
    const Tracer::Pass& m_pass;
    const std::string& m_scene;
    DeepRayReader* m_kept;
    FlatImage& m_flat;
    DeepWriter* m_deep;
    RowBlock m_kept_rows, m_merged;
};

// Commits the deep file while the flat image is encoded, then the image after it: both
// appear or neither.
Status commit_outputs(DeepWriter* deep, const std::string& deep_path,
                      const std::string& image_path, const FlatImage& flat,
                      const FlatImageInfo& info) {
    PendingOutput first;
    if (deep) {
        if (Status s = deep->close(); !s)
            return s;
        if (!deep_path.empty()) { // else the rays are kept in memory alone
            first.path = deep_path;
            first.commit = [deep] { return deep->commit(); };
        }
    }
    return commit_in_order(first, [&]() -> Expected<PendingOutput> {
        if (image_path.empty())
            return PendingOutput{};
        return write_flat_image_uncommitted(image_path, flat, info);
    });
}

} // namespace

Expected<std::unique_ptr<DeepWriter>> Tracer::open_deep(const Pass& pass) const {
    if (pass.deep.empty() && !pass.keep_rays && !pass.sums)
        return std::unique_ptr<DeepWriter>();
    const ViewCamera view(m_camera, m_options.width, m_options.height);
    DeepFileInfo info;
    info.spp = pass.targets ? 0 : int(pass.spp);
    info.seed = m_options.integrator.seed;
    info.scene = scene_identity(m_settings.scene);
    info.camera = m_camera_name;
    info.max_depth = m_options.integrator.max_depth;
    info.background = m_options.integrator.background;
    info.world_to_camera = view.world_to_camera();
    info.world_to_ndc = view.world_to_ndc();
    const Imath::Box2i window =
        pass.region.isEmpty()
            ? Imath::Box2i(Imath::V2i(0, 0),
                           Imath::V2i(m_options.width - 1, m_options.height - 1))
            : pass.region;
    auto writer =
        pass.deep.empty()
            ? Expected<std::unique_ptr<DeepWriter>>(DeepWriter::create_in_memory(
                  m_options.width, m_options.height, window, info, pass.keep_rays))
            : DeepWriter::create(pass.deep, m_options.width, m_options.height, window,
                                 info, pass.compression);
    if (!writer)
        return writer;
    if (!pass.deep.empty() && pass.keep_rays)
        (*writer)->keep_in(pass.keep_rays);
    if (const std::shared_ptr<SumsImage> sums = pass.sums) {
        sums->data_window = window;
        sums->display_window = Imath::Box2i(
            Imath::V2i(0, 0), Imath::V2i(m_options.width - 1, m_options.height - 1));
        sums->pixels.assign(size_t(window.max.x - window.min.x + 1) *
                                size_t(window.max.y - window.min.y + 1),
                            PixelSums{});
        sums->bad_colour = 0;
        (*writer)->observe(
            [sums](const DeepBlockLayout& block) { add_block_sums(block, *sums); });
    }
    return writer;
}

Expected<Tracer::PassStats> Tracer::trace(const Pass& pass,
                                          const Progress& progress) const {
    RenderOptions options = m_options;
    options.region = pass.region;
    const Imath::Box2i window = render_window(options);
    const int width = window.max.x - window.min.x + 1;
    if (!pass.region.isEmpty() &&
        (window.min.x < 0 || window.min.y < 0 || window.max.x >= m_options.width ||
         window.max.y >= m_options.height || window.min.x > window.max.x ||
         window.min.y > window.max.y))
        return Error{m_settings.scene + ": region " + region_text(window) +
                     " is not inside the " + std::to_string(m_options.width) + "x" +
                     std::to_string(m_options.height) + " frame"};
    PassStats stats;

    // Read the resumed rays, in chunks of the render's own blocks of rows
    auto resumed = read_resumed(pass, m_settings.max_memory, m_camera_name, window,
                                m_options.width, m_options.height, block_rows(options));
    if (!resumed)
        return Error{resumed.error()};
    DeepRayReader* kept = resumed->reader ? &*resumed->reader : nullptr;
    if (kept)
        options.rows_per_block = kept->rows_per_chunk();
    stats.kept = resumed->kept;

    // Or go on from the earlier passes' flat image
    std::shared_ptr<FlatImage> flat = pass.flat;
    if (flat) {
        if (kept || !pass.deep.empty() || pass.keep_rays || pass.sums)
            return Error{m_settings.scene +
                         ": a pass that goes on from a flat image resumes no rays and "
                         "writes no deep file or sums"};
        if (flat->window() != window)
            return Error{m_settings.scene + ": the flat image of the window " +
                         region_text(flat->window()) + " goes on in " +
                         region_text(window)};
        resumed->have = flat->counts();
        stats.kept =
            std::accumulate(resumed->have.begin(), resumed->have.end(), uint64_t(0));
    } else {
        flat = std::make_shared<FlatImage>(window, m_options.width, m_options.height);
    }

    // Ask each pixel for its missing rays
    auto request = pixel_requests(pass, resumed->have, width);
    if (!request)
        return Error{request.error()};

    if (Status s = check_block_memory(pass, options, *request, kept != nullptr,
                                      m_settings.max_memory, m_settings.scene);
        !s)
        return Error{s.error()};

    // Open the deep file
    auto deep = open_deep(pass);
    if (!deep)
        return Error{deep.error()};

    // Render into the flat image and the deep file
    PassSink pass_sink(pass, m_settings.scene, kept, *flat, deep->get());
    bool sink_failed = false;
    const RowSink sink = [&](const RowBlock& block) {
        Status s = pass_sink(block);
        sink_failed = !s;
        return s;
    };
    const auto render_stats =
        render(*m_render_scene, m_camera, options, *request, sink, progress);
    if (!render_stats)
        return Error{sink_failed ? render_stats.error()
                                 : m_settings.scene + ": " + render_stats.error()};
    stats.render = *render_stats;
    stats.traced = render_stats->rays.camera;
    stats.mean_luminance = flat->mean_luminance();
    if (pass.stop && pass.stop->load())
        return Error{m_settings.scene + ": interrupted"};

    // Commit the outputs
    const ViewCamera view(m_camera, m_options.width, m_options.height);
    FlatImageInfo info;
    info.scene = scene_identity(m_settings.scene);
    info.camera = m_camera_name;
    info.world_to_camera = view.world_to_camera();
    info.world_to_ndc = view.world_to_ndc();
    info.seconds = render_stats->seconds;
    if (pass.run_start)
        info.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                                     *pass.run_start)
                           .count();
    info.passes = pass.passes;
    info.criterion = pass.criterion;
    if (Status s = commit_outputs(deep->get(), pass.deep, pass.image, *flat, info); !s)
        return Error{s.error()};
    if (pass.keep_flat)
        *pass.keep_flat = std::move(*flat);
    return stats;
}

std::optional<std::string> Tracer::dark_warning(double mean_luminance) const {
    if (!m_emitters_only || mean_luminance >= kDarkLuminance)
        return std::nullopt;
    char figures[64];
    std::snprintf(figures, sizeof figures, "mean luminance %.2g, below %g",
                  mean_luminance, kDarkLuminance);
    return m_settings.scene + ": lit only by emitters, and it renders dark (" + figures +
           "); give --background R,G,B (e.g. 1,1,1) to light it";
}

Expected<Tracer::PassStats> run_trace(const TraceRun& run,
                                      const std::function<void(const std::string&)>& warn,
                                      const Progress& progress) {
    // Take the resumed file's settings and load the scene
    TraceSettings settings = run.settings;
    if (!run.pass.resume.empty())
        if (Status s = inherit_from_deep(run.pass.resume, settings); !s)
            return Error{s.error()};
    auto tracer = Tracer::create(settings);
    if (!tracer)
        return Error{tracer.error()};
    if (warn)
        for (const std::string& w : (*tracer)->warnings())
            warn(w);

    // Read the sample-count map
    Tracer::Pass pass = run.pass;
    SppMap map;
    if (!run.spp_map.empty()) {
        auto read = read_spp_map(run.spp_map, settings.max_memory, run.max_spp);
        if (!read)
            return Error{read.error()};
        map = std::move(*read);
        const Imath::Box2i& w = map.data_window;
        const int width = (*tracer)->width(), height = (*tracer)->height();
        const Imath::Box2i& r = pass.region;
        if (r.isEmpty() && (w.min.x != 0 || w.min.y != 0 || w.max.x + 1 != width ||
                            w.max.y + 1 != height))
            return Error{run.spp_map + ": map of " +
                         std::to_string(w.max.x - w.min.x + 1) + "x" +
                         std::to_string(w.max.y - w.min.y + 1) + " pixels at (" +
                         std::to_string(w.min.x) + ", " + std::to_string(w.min.y) +
                         ") does not cover the " + std::to_string(width) + "x" +
                         std::to_string(height) + " image"};
        if (!r.isEmpty() && w != r)
            return Error{run.spp_map + ": map of the window " + region_text(w) +
                         ", not of the region " + region_text(r)};
        pass.targets = &map.spp;
    }

    // Trace the pass; the map's own complaints name the map
    auto stats = (*tracer)->trace(pass, progress);
    if (!stats && stats.error().rfind("sample-count map", 0) == 0)
        return Error{run.spp_map + ": " + stats.error()};
    // A resumed file's background is its own: it was warned of when first traced
    if (stats && warn && run.pass.resume.empty())
        if (auto w = (*tracer)->dark_warning(stats->mean_luminance))
            warn(*w);
    return stats;
}

} // namespace pixent
