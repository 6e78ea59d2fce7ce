// The unidirectional path tracer: next-event estimation on emissive
// triangles (chosen by power) and on punctual lights, MIS by the power
// heuristic between BSDF and emitter sampling, Russian roulette after
// three bounces.
#pragma once

#include "sampler/format/deep_schema.h"
#include "tracer/camera.h"
#include "tracer/kernel/sequence.h"
#include "tracer/render_scene.h"

#include <cstdint>

namespace pixent {

struct RayCounts {
    uint64_t camera = 0, shadow = 0, bounce = 0;
    uint64_t total() const { return camera + shadow + bounce; }
    RayCounts& operator+=(const RayCounts& o) {
        camera += o.camera;
        shadow += o.shadow;
        bounce += o.bounce;
        return *this;
    }
};

struct IntegratorOptions {
    int max_depth = 5; // scattering events; 0 = emitted light only, 1 = direct lighting
    Imath::V3f background{0, 0, 0}; // radiance seen by escaping rays
    bool specular = true;           // false = Lambert only (validation)
    uint32_t seed = 0;
};

// Traces ray `index` of pixel (x, y): a pure function of the scene, the
// options, the camera and (seed, x, y, index).
RaySample trace_ray(const RenderScene& scene, const ViewCamera& camera,
                    const IntegratorOptions& options, int x, int y, uint32_t index,
                    RayCounts& counts);
// Rays first .. first + count - 1 of pixel (x, y) into out[0 .. count - 1], in packets
// of up to eight traced in lockstep, so that Embree traces each bounce's rays, and each
// vertex's shadow rays towards one light, as one packet. A packet is an aligned block of
// the pixel's sequence (rays 8k .. 8k + 7, or the part of one asked for), so a ray has
// the same companions however the pixel's rays are split into calls at multiples of
// eight. Every ray makes the draws trace_ray makes and takes the same branches; Embree's
// packet kernels can differ from its single-ray one at an edge a shadow ray grazes, so
// a few rays in 10^5 may not be trace_ray's. `keys` must be PixelKeys(options.seed,
// x, y), used by one thread at a time.
void trace_rays(const RenderScene& scene, const ViewCamera& camera,
                const IntegratorOptions& options, PixelKeys& keys, int x, int y,
                uint32_t first, uint32_t count, RaySample* out, RayCounts& counts);

} // namespace pixent
