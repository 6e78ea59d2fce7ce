// The maps file's schema (docs/file-formats.md section 4): its channels in the order of
// a pixel's floats, its header attributes, and the plugin's open options, which share
// the attributes' names. The processor computes the maps (sampler/maps.h); the names,
// the order and the header are defined here, for the writer, the plugin and the
// programs.
#pragma once

#include "sampler/format/exr_output.h"

#include <Imath/ImathBox.h>

#include <array>
#include <string>
#include <string_view>
#include <vector>

namespace pixent {

// The maps' channels, in docs/file-formats.md section 4's order.
enum class MapChannel {
    R,
    G,
    B,
    spp,
    H_R,
    H_G,
    H_B,
    Q_R,
    Q_G,
    Q_B,
    Q,
    C_R,
    C_G,
    C_B,
    C,
    CB_R,
    CB_G,
    CB_B,
    CB,
    Hg,
    Qg,
    Cg,
    CgB,
    CgL,
    mitchell_R,
    mitchell_G,
    mitchell_B,
    mitchell,
    p,
    pd,
    blend,
    var,
    sigma,
    sigma3,
    halfbuf,
    relerr,
    relsigma,
    relsigma3,
    dispsigma,
    dispsigma3,
};
inline constexpr int kMapChannelCount = 40;

// The channels' names, one per MapChannel in its order.
inline constexpr std::array<std::string_view, kMapChannelCount> kMapChannelNames = {
    "R",          "G",          "B",          "spp",       "H.R",     "H.G",
    "H.B",        "Q.R",        "Q.G",        "Q.B",       "Q",       "C.R",
    "C.G",        "C.B",        "C",          "CB.R",      "CB.G",    "CB.B",
    "CB",         "Hg",         "Qg",         "Cg",        "CgB",     "CgL",
    "mitchell.R", "mitchell.G", "mitchell.B", "mitchell",  "p",       "pd",
    "blend",      "var",        "sigma",      "sigma3",    "halfbuf", "relerr",
    "relsigma",   "relsigma3",  "dispsigma",  "dispsigma3"};
static_assert(int(MapChannel::dispsigma3) + 1 == kMapChannelCount);

constexpr std::string_view map_channel_name(MapChannel channel) {
    return kMapChannelNames[size_t(channel)];
}
static_assert(map_channel_name(MapChannel::H_R) == "H.R" &&
              map_channel_name(MapChannel::Hg) == "Hg" &&
              map_channel_name(MapChannel::mitchell_R) == "mitchell.R" &&
              map_channel_name(MapChannel::var) == "var" &&
              map_channel_name(MapChannel::sigma3) == "sigma3");

// The same names as strings, in order.
const std::vector<std::string>& map_channel_names();
// The index of a channel by its name, or -1. Every channel may serve as the criterion
// that shares the next pass's rays out.
int map_channel_index(std::string_view name);
// Why `name`, given to `option`, names no map: the nearest name when one is close, and
// every name, e.g. "--criterion: unknown map 'CBB' (did you mean CB?); the maps: R, G,
// B, spp, ...".
std::string unknown_map_message(std::string_view option, std::string_view name);

// The prefix of every attribute pixent writes, and of the plugin's open options.
inline constexpr std::string_view kAttributePrefix = "pixent:";

// The maps file's header attributes: δ of eq. 20 (float), the colour weights α of
// eq. 2, 15 and 16 (V3f), the blend's terms ("CB+CgB"), the image-plane entropies HT
// and HI of eq. 5 and 7 per colour (V3f) and for the geometric factor (HTg, HIg:
// float), whether the geometric maps were made (int) and the channels' names in order
// ("R,G,B,spp,...").
namespace maps_attribute {
inline constexpr const char* kDelta = "pixent:delta";
inline constexpr const char* kWeights = "pixent:weights";
inline constexpr const char* kBlend = "pixent:blend";
inline constexpr const char* kHT = "pixent:HT";
inline constexpr const char* kHI = "pixent:HI";
inline constexpr const char* kHTg = "pixent:HTg";
inline constexpr const char* kHIg = "pixent:HIg";
inline constexpr const char* kGeometric = "pixent:geometric";
inline constexpr const char* kChannels = "pixent:channels";
} // namespace maps_attribute

// The plugin's open options (an ImageSpec's attributes): the first three are the maps
// file's attributes of the same names, the last bounds the memory of a computation.
namespace maps_option {
inline constexpr const char* kDelta = maps_attribute::kDelta;
inline constexpr const char* kWeights = maps_attribute::kWeights;
inline constexpr const char* kBlend = maps_attribute::kBlend;
inline constexpr const char* kMaxMemory = "pixent:max_memory";
} // namespace maps_option

// The values of a maps file's header.
struct MapsHeader {
    Imath::Box2i data_window;
    Imath::Box2i display_window;
    double delta = 0;
    std::array<double, 3> weights{};
    std::string blend;
    std::array<double, 3> HT{}, HI{};
    double HTg = 0, HIg = 0;
    bool geometric = false;
};

// True when `header` is a maps file's: it names the maps' channels (pixent:channels) or
// holds every one of them.
bool is_maps_header(const Imf::Header& header);

// The maps image: the float channels above and the header's attributes.
FloatExrSpec maps_file_spec(const MapsHeader& header);

} // namespace pixent
