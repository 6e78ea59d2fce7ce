#include "tracer/embree_scene.h"

#include "tracer/hash.h"

#include <algorithm>
#include <cstring>

namespace pixent {

namespace {

const char* error_name(RTCError code) {
    switch (code) {
    case RTC_ERROR_NONE:
        return "no error";
    case RTC_ERROR_UNKNOWN:
        return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT:
        return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION:
        return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY:
        return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU:
        return "unsupported CPU";
    case RTC_ERROR_CANCELLED:
        return "cancelled";
    }
    return "error";
}

} // namespace

void EmbreeDevice::on_error(void* user, RTCError code, const char* message) {
    auto* self = static_cast<EmbreeDevice*>(user);
    std::lock_guard<std::mutex> lock(self->m_mutex);
    if (self->m_error.empty())
        self->m_error = std::string("Embree: ") + error_name(code) +
                        (message && *message ? std::string(": ") + message : "");
}

// Called before or after each allocation (bytes > 0) and release (bytes < 0), from
// any of Embree's threads; false cancels the allocation, which then happens only if it
// was reported after the fact (post).
bool EmbreeDevice::on_memory(void* user, ssize_t bytes, bool post) {
    auto* self = static_cast<EmbreeDevice*>(user);
    const int64_t now = self->m_bytes.fetch_add(int64_t(bytes)) + int64_t(bytes);
    if (bytes <= 0)
        return true;
    const uint64_t limit = self->m_limit.load();
    if (limit && now > 0 && uint64_t(now) > limit) {
        if (!post)
            self->m_bytes.fetch_sub(int64_t(bytes));
        self->m_refused.store(true);
        return false;
    }
    for (int64_t peak = self->m_peak.load();
         now > peak && !self->m_peak.compare_exchange_weak(peak, now);)
        ;
    return true;
}

Expected<std::unique_ptr<EmbreeDevice>> EmbreeDevice::create(const std::string& config) {
    std::unique_ptr<EmbreeDevice> device(new EmbreeDevice);
    device->m_device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
    if (!device->m_device)
        return Error{std::string("Embree: cannot create a device: ") +
                     error_name(rtcGetDeviceError(nullptr))};
    rtcSetDeviceErrorFunction(device->m_device, &EmbreeDevice::on_error, device.get());
    rtcSetDeviceMemoryMonitorFunction(device->m_device, &EmbreeDevice::on_memory,
                                      device.get());
    return device;
}

EmbreeDevice::~EmbreeDevice() {
    if (m_device)
        rtcReleaseDevice(m_device);
}

std::string EmbreeDevice::error() const {
    std::lock_guard<std::mutex> lock(m_mutex);
    return m_error;
}

// Rejects the hits that fall where a MASK material is cut out, for rtcIntersect1 and
// rtcOccluded1 alike, so that camera, bounce and shadow rays all pass through the holes
namespace {

// The uniform number that decides whether ray i of a filter call passes through a BLEND
// surface's triangle: a hash of the ray (origin and direction, themselves a function of
// its draws) and of the triangle, so that the same ray meets the same triangle the same
// way however often Embree tests it, and its decisions at two triangles are independent.
float blend_draw(const RTCFilterFunctionNArguments* args, unsigned i) {
    auto bits = [](float a, float b) {
        uint32_t x, y;
        std::memcpy(&x, &a, 4);
        std::memcpy(&y, &b, 4);
        return uint64_t(x) << 32 | y;
    };
    const unsigned n = args->N;
    const uint64_t h =
        mix_hash(bits(RTCRayN_org_x(args->ray, n, i), RTCRayN_org_y(args->ray, n, i)),
                 bits(RTCRayN_org_z(args->ray, n, i), RTCRayN_dir_x(args->ray, n, i)),
                 bits(RTCRayN_dir_y(args->ray, n, i), RTCRayN_dir_z(args->ray, n, i)),
                 uint64_t(RTCHitN_geomID(args->hit, n, i)) << 32 |
                     RTCHitN_primID(args->hit, n, i));
    return float(h >> 40) * 0x1p-24f;
}

} // namespace

void EmbreeScene::alpha_filter(const RTCFilterFunctionNArguments* args) {
    const auto* masked = static_cast<const Masked*>(args->geometryUserPtr);
    for (unsigned i = 0; i < args->N; ++i) {
        if (args->valid[i] != -1)
            continue;
        const unsigned prim = RTCHitN_primID(args->hit, args->N, i);
        if (passes_through(*masked->scene, *masked->mesh, prim,
                           RTCHitN_u(args->hit, args->N, i),
                           RTCHitN_v(args->hit, args->N, i),
                           masked->blend ? blend_draw(args, i) : 0.0f))
            args->valid[i] = 0;
    }
}

Expected<std::unique_ptr<EmbreeScene>>
EmbreeScene::create(std::shared_ptr<EmbreeDevice> device, const Scene& scene) {
    std::unique_ptr<EmbreeScene> owner(new EmbreeScene);
    owner->m_device = device;
    RTCDevice dev = device->handle();
    owner->m_scene = rtcNewScene(dev);
    rtcSetSceneBuildQuality(owner->m_scene, RTC_BUILD_QUALITY_HIGH);
    owner->m_masked.resize(scene.meshes.size());
    for (size_t k = 0; k < scene.meshes.size(); ++k) {
        const Mesh& mesh = scene.meshes[k];
        RTCGeometry geom = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
        const size_t nv = mesh.positions.size();
        const size_t nt = mesh.indices.size() / 3;
        auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
            geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), nv));
        auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
            geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), nt));
        if (vertices && nv)
            std::memcpy(vertices, mesh.positions.data(), nv * 3 * sizeof(float));
        if (indices && nt)
            std::memcpy(indices, mesh.indices.data(), nt * 3 * sizeof(unsigned));
        const int material = mesh.material;
        if (material >= 0 && size_t(material) < scene.materials.size() &&
            scene.materials[size_t(material)].alpha_mode != Material::AlphaMode::Opaque) {
            owner->m_masked[k] = {&scene, &mesh,
                                  scene.materials[size_t(material)].alpha_mode ==
                                      Material::AlphaMode::Blend};
            rtcSetGeometryUserData(geom, &owner->m_masked[k]);
            rtcSetGeometryIntersectFilterFunction(geom, &EmbreeScene::alpha_filter);
            rtcSetGeometryOccludedFilterFunction(geom, &EmbreeScene::alpha_filter);
        }
        rtcCommitGeometry(geom);
        // Geometry IDs follow the attach order, so mesh k gets ID k.
        rtcAttachGeometryByID(owner->m_scene, geom, unsigned(k));
        rtcReleaseGeometry(geom);
    }
    rtcCommitScene(owner->m_scene);
    if (std::string error = device->error(); !error.empty())
        return Error{error};
    return owner;
}

EmbreeScene::~EmbreeScene() {
    if (m_scene)
        rtcReleaseScene(m_scene);
}

} // namespace pixent
