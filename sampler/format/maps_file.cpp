#include "sampler/format/maps_file.h"

#include <OpenEXR/ImfFloatAttribute.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfVecAttribute.h>
#include <OpenImageIO/strutil.h>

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
    h.insert(a::kChannels,
             Imf::StringAttribute(OIIO::Strutil::join(map_channel_names(), ",")));
    return spec;
}

} // namespace pixent
