// pixent-trace's and pixent-render's one option set for the scene, the camera, the
// lights, the depth and the files (docs/file-formats.md section 1): declared once, read
// once, so that both programs take the same flags with the same meaning.
#pragma once

#include "sampler/core/cli.h"
#include "sampler/format/deep_writer.h"
#include "tracer/tracer.h"

#include <string>

namespace pixent::cli {

// The shared options as given.
struct TraceOptionText {
    std::string camera, background, compression = "zips";
    OptionText width, height, seed, max_depth, max_memory;
    bool no_specular = false;
};

// What the shared options set.
struct TraceOptionValues {
    TraceSettings settings; // all but the scene
    DeepCompression compression = DeepCompression::Zips;
};

// Declares --width, --height, --seed, --camera, --max-depth, --background,
// --no-specular, --deep-compression and --max-memory.
void declare_trace_options(CLI::App& app, TraceOptionText& text);

// Reads the shared options strictly into `values` (the memory limit defaults to half of
// physical memory); the error names the flag, the value and what it takes, for
// usage_error.
Status check_trace_options(const TraceOptionText& text, TraceOptionValues& values);

} // namespace pixent::cli
