// One tracing pass as the programs run it: a uniform first pass, a pass that gives
// each pixel the count of a sample-count map, or a second pass that resumes a deep
// file and traces only each pixel's missing rays (docs/file-formats.md sections 5 and 6).
#pragma once

#include "sampler/core/expected.h"
#include "sampler/core/progress.h"
#include "sampler/format/deep_writer.h"
#include "sampler/maps.h"
#include "tracer/flat_image.h"
#include "tracer/kernel/integrator.h"
#include "tracer/render.h"
#include "tracer/render_scene.h"
#include "tracer/scene.h"

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace pixent {

// What fixes the rays of a pixel: the scene, the camera, the resolution, the seed and
// the integrator. Unset values take their defaults, or, when resuming, the deep file's.
struct TraceSettings {
    std::string scene;            // path of the .gltf / .glb
    std::string camera;           // "" = the first camera, a number, or a name
    int width = 0, height = 0;    // 0 = from the other and the camera's aspect
    std::optional<uint32_t> seed; // default 0
    std::optional<int> max_depth; // default 5
    std::optional<Imath::V3f> background;
    bool specular = true;
    uint64_t max_memory = 0; // refuse a scene or image needing more (0: no limit)
};

// The default scene: the Cornell box installed in share/pixent beside the program,
// else the source tree's (for the build tree).
std::string default_scene();

// The scene's absolute path, as pixent:scene records it.
std::string scene_identity(const std::string& path);

// Reads what a deep file's header says of its rays and checks it against `settings`:
// a value given in both that differs is an error naming both; a value given only by
// the file is taken from it. Also checks that the file holds pixent's ray channels.
Status inherit_from_deep(const std::string& deep_path, TraceSettings& settings);

// A region of the frame as the programs write it, "X0,Y0,X1,Y1", inclusive bounds as
// OpenEXR's data window (docs/file-formats.md section 1), and its parser.
std::string region_text(const Imath::Box2i& region);
Expected<Imath::Box2i> parse_region(const std::string& text);

// A loaded scene with its camera, resolution and Embree scene, ready for passes.
class Tracer {
public:
    static Expected<std::unique_ptr<Tracer>> create(const TraceSettings& settings);
    ~Tracer();

    int width() const { return m_options.width; }
    int height() const { return m_options.height; }
    const TraceSettings& settings() const { return m_settings; }
    const std::vector<std::string>& warnings() const { return m_warnings; }

    struct Pass {
        uint32_t spp = 8; // uniform count, when there is no map
        const std::vector<uint32_t>* targets =
            nullptr;        // per-pixel totals, scanline order
        std::string resume; // deep file whose rays are kept ("" = none)
        // When set, the kept rays are read from here instead, `resume` naming them.
        std::shared_ptr<const DeepImage> resume_rays;
        std::string image; // flat image ("" = none)
        // What the flat image's header says of pixent-render's run (0, "": nothing)
        int passes = 0;
        std::string criterion;
        // When set, the flat image's pixent:render_time is the seconds from here (the
        // run's start) to the image, not the pass's tracing alone.
        std::optional<std::chrono::steady_clock::time_point> run_start;
        std::string deep; // deep file ("" = none)
        // When set, every ray of the pass is also kept here, as the deep file holds it
        // (DeepWriter::keep_in), whether or not the file is written.
        std::shared_ptr<DeepImage> keep_rays;
        // When set, each pixel's sums over its rays, the kept ones and the new as the
        // deep file holds them, are gathered here (add_block_sums: the groups it
        // names), whether or not the file is written: what the maps of the pass are
        // made from without reading its rays back.
        std::shared_ptr<SumsImage> sums;
        // When set, the pass's flat image, its sums over every ray of the pass, is moved
        // here once written, for the next pass to go on from (`flat`).
        std::shared_ptr<FlatImage> keep_flat;
        // When set, the flat image of every ray of the earlier passes (their keep_flat):
        // each pixel's rays are traced from its count there, and the pass's image is of
        // them all, without the earlier rays. Not with `resume`, `deep`, `keep_rays` or
        // `sums`, which would lack them.
        std::shared_ptr<FlatImage> flat;
        // The window traced, inclusive bounds (empty: the full frame): the image, the
        // deep file, `targets` and `resume` cover it alone, the data window inside the
        // full display window (docs/file-formats.md section 1).
        Imath::Box2i region;
        DeepCompression compression = DeepCompression::Zips;
        // Polled between row blocks: once true the pass stops, writes nothing and
        // fails with "interrupted" (a signal handler's flag).
        const std::atomic<bool>* stop = nullptr;
    };
    struct PassStats {
        RenderStats render;
        uint64_t kept = 0;         // rays read back from `resume`
        uint64_t traced = 0;       // camera rays traced in this pass
        double mean_luminance = 0; // of the flat image, over its pixels
    };
    // Runs one pass. Outputs appear whole or not at all.
    Expected<PassStats> trace(const Pass& pass, const Progress& progress) const;
    // The warning of a scene lit only by emitters, without --background, whose first
    // pass renders dark (docs/renderer.md, "Scenes lit by small emitters"), or none.
    std::optional<std::string> dark_warning(double mean_luminance) const;

private:
    Tracer() = default;
    // The pass's deep file at its temporary name, or none.
    Expected<std::unique_ptr<DeepWriter>> open_deep(const Pass& pass) const;

    TraceSettings m_settings;
    Scene m_scene;
    Camera m_camera;
    std::string m_camera_name;
    std::unique_ptr<RenderScene> m_render_scene;
    RenderOptions m_options;
    std::vector<std::string> m_warnings;
    bool m_emitters_only = false; // no --background, no light, emissive triangles
};

// One run of pixent-trace: a pass of `settings` that reads its per-pixel totals from
// the sample-count map at `spp_map` ("" = uniform, pass.spp) and, when pass.resume is
// set, takes the resumed file's settings (inherit_from_deep) and keeps its rays. The
// map's data window must be the pass's region (the full frame without one), and no
// count of it above max_spp.
struct TraceRun {
    TraceSettings settings;
    Tracer::Pass pass; // pass.targets is set from spp_map
    std::string spp_map;
    uint32_t max_spp = 1024; // a map's count above this is refused
};
// Loads the scene, hands its warnings to `warn`, reads the map and traces the pass.
// Every message names the file it is about.
Expected<Tracer::PassStats> run_trace(const TraceRun& run,
                                      const std::function<void(const std::string&)>& warn,
                                      const Progress& progress);

} // namespace pixent
