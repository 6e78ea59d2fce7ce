// trace_rays' choice between the packet path tracer's builds (paths.h).
#include "tracer/kernel/integrator.h"

#include "tracer/kernel/paths.h"

namespace pixent {

bool avx2_paths() {
#if PIXENT_AVX2_PATHS
    static const bool avx2 = __builtin_cpu_supports("avx2");
    return avx2;
#else
    return false;
#endif
}

void trace_rays(const RenderScene& rscene, const ViewCamera& camera,
                const IntegratorOptions& options, PixelKeys& keys, int x, int y,
                uint32_t first, uint32_t count, RaySample* out, RayCounts& counts) {
#if PIXENT_AVX2_PATHS
    if (avx2_paths()) {
        paths::avx2::trace_rays(rscene, camera, options, keys, x, y, first, count, out,
                                counts);
        return;
    }
#endif
    paths::baseline::trace_rays(rscene, camera, options, keys, x, y, first, count, out,
                                counts);
}

RaySample trace_ray(const RenderScene& rscene, const ViewCamera& camera,
                    const IntegratorOptions& options, int x, int y, uint32_t index,
                    RayCounts& counts) {
    PixelKeys keys(options.seed, x, y);
    RaySample out;
    trace_rays(rscene, camera, options, keys, x, y, index, 1, &out, counts);
    return out;
}

} // namespace pixent
