// The packet path tracer behind trace_rays (integrator.h), in its two builds: for
// baseline x86-64 and for AVX2 (wide.h). Both give the same bits for every ray;
// integrator.cpp's trace_rays calls the one the CPU runs. Internal to the tracer and
// its tests.
#pragma once

#include "tracer/kernel/integrator.h"

namespace pixent::paths {

namespace baseline {
void trace_rays(const RenderScene& scene, const ViewCamera& camera,
                const IntegratorOptions& options, PixelKeys& keys, int x, int y,
                uint32_t first, uint32_t count, RaySample* out, RayCounts& counts);
} // namespace baseline

// Only where the CPU has AVX2 (avx2_paths()), and only in an x86-64 build, which defines
// PIXENT_AVX2_PATHS
namespace avx2 {
void trace_rays(const RenderScene& scene, const ViewCamera& camera,
                const IntegratorOptions& options, PixelKeys& keys, int x, int y,
                uint32_t first, uint32_t count, RaySample* out, RayCounts& counts);
} // namespace avx2

} // namespace pixent::paths

namespace pixent {

// Whether trace_rays runs the AVX2 build: in an x86-64 build, on a CPU with AVX2.
bool avx2_paths();

} // namespace pixent
