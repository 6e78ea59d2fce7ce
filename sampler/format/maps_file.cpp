#include "sampler/format/maps_file.h"

#include "sampler/core/text.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFloatAttribute.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfVecAttribute.h>

#include <algorithm>
#include <cctype>

namespace pixent {

const std::vector<std::string>& map_channel_names() {
    static const std::vector<std::string> names(kMapChannelNames.begin(),
                                                kMapChannelNames.end());
    return names;
}

int map_channel_index(std::string_view name) {
    for (size_t i = 0; i < kMapChannelNames.size(); ++i)
        if (kMapChannelNames[i] == name)
            return int(i);
    return -1;
}

namespace {

// Edits (insertions, deletions, substitutions) from `a` to `b`, ignoring case.
size_t edit_distance(std::string_view a, std::string_view b) {
    std::vector<size_t> row(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j)
        row[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
        size_t diagonal = row[0];
        row[0] = i;
        for (size_t j = 1; j <= b.size(); ++j) {
            const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                              std::tolower(static_cast<unsigned char>(b[j - 1]));
            const size_t next =
                std::min({row[j] + 1, row[j - 1] + 1, diagonal + (same ? 0 : 1)});
            diagonal = row[j];
            row[j] = next;
        }
    }
    return row[b.size()];
}

} // namespace

std::string unknown_map_message(std::string_view option, std::string_view name) {
    // The nearest name, at most two edits away and not a whole rewrite; of two as
    // near, the shorter
    std::string_view nearest;
    size_t best = std::min<size_t>(2, std::max<size_t>(name.size(), 1) - 1);
    for (std::string_view candidate : kMapChannelNames) {
        const size_t d = edit_distance(name, candidate);
        if (d > best)
            continue;
        if (nearest.empty() || d < best || candidate.size() < nearest.size()) {
            nearest = candidate;
            best = d;
        }
    }
    std::string message =
        std::string(option) + ": unknown map '" + std::string(name) + "'";
    if (!nearest.empty())
        message += " (did you mean " + std::string(nearest) + "?)";
    return message + "; the maps: " + join(map_channel_names(), ", ");
}

bool is_maps_header(const Imf::Header& header) {
    if (header.findTypedAttribute<Imf::StringAttribute>(maps_attribute::kChannels))
        return true;
    return std::all_of(kMapChannelNames.begin(), kMapChannelNames.end(),
                       [&](std::string_view name) {
                           return header.channels().findChannel(std::string(name));
                       });
}

FloatExrSpec maps_file_spec(const MapsHeader& values) {
    // Noisy float maps shrink by a quarter at best under zip, which would double the
    // processor's time: they are stored as they are.
    FloatExrSpec spec(values.data_window, values.display_window, map_channel_names(),
                      Imf::NO_COMPRESSION);
    Imf::Header& h = spec.header;
    auto v3f = [](const std::array<double, 3>& v) {
        return Imf::V3fAttribute(Imath::V3f(float(v[0]), float(v[1]), float(v[2])));
    };
    namespace a = maps_attribute;
    h.insert(a::kDelta, Imf::FloatAttribute(float(values.delta)));
    h.insert(a::kWeights, v3f(values.weights));
    h.insert(a::kBlend, Imf::StringAttribute(values.blend));
    h.insert(a::kHT, v3f(values.HT));
    h.insert(a::kHI, v3f(values.HI));
    h.insert(a::kHTg, Imf::FloatAttribute(float(values.HTg)));
    h.insert(a::kHIg, Imf::FloatAttribute(float(values.HIg)));
    h.insert(a::kGeometric, Imf::IntAttribute(int(values.geometric)));
    h.insert(a::kChannels, Imf::StringAttribute(join(map_channel_names(), ",")));
    return spec;
}

} // namespace pixent
