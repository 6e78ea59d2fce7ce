#include "tracer/cmd/trace_options.h"

#include "sampler/core/memory_limit.h"

#include <cmath>
#include <sstream>

namespace pixent::cli {

namespace {

bool parse_rgb(const std::string& text, Imath::V3f& rgb) {
    std::istringstream in(text);
    char c1 = 0, c2 = 0;
    if (!(in >> rgb.x >> c1 >> rgb.y >> c2 >> rgb.z) || c1 != ',' || c2 != ',')
        return false;
    in >> std::ws;
    return in.eof() && std::isfinite(rgb.x) && std::isfinite(rgb.y) &&
           std::isfinite(rgb.z) && rgb.x >= 0 && rgb.y >= 0 && rgb.z >= 0;
}

} // namespace

void declare_trace_options(CLI::App& app, TraceOptionText& c) {
    section(app, "Scene, camera, lights and files (pixent-trace and pixent-render):");
    text_option(app, "--width", "W", c.width)
        ->description("Image width (default 512, or from --height and the aspect ratio)");
    text_option(app, "--height", "H", c.height)
        ->description(
            "Image height (default from the width and the camera's aspect ratio, 1 when "
            "the camera gives none)");
    text_option(app, "--seed", "S", c.seed)
        ->description("Seed of the sample sequence, a non-negative integer (default 0)");
    app.add_option("--camera", c.camera,
                   "glTF camera by index or name (default the first; a framing camera if "
                   "none)")
        ->type_name("N|NAME");
    text_option(app, "--max-depth", "D", c.max_depth)
        ->description("Bounces: 0 = emitted light only, 1 = direct lighting (default 5)");
    app.add_option(
           "--background", c.background,
           "Radiance of escaping rays (default 0,0,0, or 1,1,1 when the scene has "
           "no lights or emitters)")
        ->type_name("R,G,B");
    app.add_flag("--no-specular", c.no_specular,
                 "Leave out the GGX lobes, reflection and transmission (Lambert only)");
    app.add_option("--deep-compression", c.compression,
                   "Deep files' compression: none, rle or zips (default zips)")
        ->type_name("C");
    text_option(app, "--max-memory", "BYTES", c.max_memory)
        ->description(
            "Refuse a scene, image or deep file needing more (K/M/G suffix; default half "
            "of physical memory)");
}

Status check_trace_options(const TraceOptionText& c, TraceOptionValues& values) {
    TraceSettings& settings = values.settings;
    settings.max_memory = default_max_memory();
    uint32_t seed = 0;
    int max_depth = 0;
    Status s;
    if (!(s = read_option("--width", c.width, parse_positive_int, settings.width)) ||
        !(s = read_option("--height", c.height, parse_positive_int, settings.height)) ||
        !(s = read_option("--seed", c.seed, parse_non_negative_int, seed)) ||
        !(s = read_option("--max-depth", c.max_depth, parse_non_negative_int,
                          max_depth)) ||
        !(s = read_option("--max-memory", c.max_memory, parse_size, settings.max_memory)))
        return s;
    if (c.seed)
        settings.seed = seed;
    if (c.max_depth)
        settings.max_depth = max_depth;
    const auto compression = parse_deep_compression(c.compression);
    if (!compression)
        return Error{"--deep-compression must be none, rle or zips, not '" +
                     c.compression + "'"};
    values.compression = *compression;
    settings.camera = c.camera;
    settings.specular = !c.no_specular;
    if (!c.background.empty()) {
        Imath::V3f background(0.0f);
        if (!parse_rgb(c.background, background))
            return Error{"--background takes three non-negative numbers r,g,b, not '" +
                         c.background + "'"};
        settings.background = background;
    }
    return {};
}

} // namespace pixent::cli
