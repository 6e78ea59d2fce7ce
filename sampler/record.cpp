#include "sampler/record.h"

#include "sampler/core/output_file.h"
#include "sampler/format/exr_output.h"

#include <memory>

namespace pixent {

namespace {

// A float EXR left at its temporary name, for commit_in_order.
PendingOutput pending(const std::string& path, std::unique_ptr<FloatExrStream> stream) {
    auto file = std::make_shared<std::unique_ptr<FloatExrStream>>(std::move(stream));
    return {path, [file] { return (*file)->commit(); }, [file] { file->reset(); }};
}

} // namespace

Status
write_maps_and_spp_map(const std::string& maps_path, const MapsSummary& summary,
                       const std::function<Status(int, int, std::span<float>)>& rows,
                       const std::string& spp_path, std::span<const uint32_t> target,
                       const SppMapInfo& info) {
    auto maps = write_float_exr_uncommitted(maps_path, maps_spec(summary), rows);
    if (!maps)
        return Error{maps.error()};
    return commit_in_order(
        pending(maps_path, std::move(*maps)), [&]() -> Expected<PendingOutput> {
            auto spp =
                write_spp_map_uncommitted(spp_path, summary.data_window, target, info);
            if (!spp)
                return Error{spp.error()};
            return pending(spp_path, std::move(*spp));
        });
}

} // namespace pixent
