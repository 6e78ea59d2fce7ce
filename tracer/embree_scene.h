// RAII owners of the Embree 3 device and scene.
//
// The device registers one error callback when it is created (as Embree's
// tutorials/minimal does); it keeps the first error, so individual Embree
// calls need no checks and the owner reports the error once.
#pragma once

#include "sampler/core/expected.h"
#include "tracer/scene.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace pixent {

class EmbreeDevice {
public:
    // `config` is Embree's device configuration string ("" = defaults).
    static Expected<std::unique_ptr<EmbreeDevice>> create(const std::string& config);
    ~EmbreeDevice();
    EmbreeDevice(const EmbreeDevice&) = delete;
    EmbreeDevice& operator=(const EmbreeDevice&) = delete;

    RTCDevice handle() const { return m_device; }
    // The first error Embree reported, "" if none.
    std::string error() const;

    // Embree's memory monitor counts every byte the device allocates; an allocation that
    // would take the count past `bytes` is refused (0: no limit), and the call that asked
    // for it fails with Embree's out-of-memory error.
    void limit_memory(uint64_t bytes) { m_limit.store(bytes); }
    // The bytes the device holds, the most it held, and whether the limit refused one.
    uint64_t memory() const { return uint64_t(std::max<int64_t>(m_bytes.load(), 0)); }
    uint64_t peak_memory() const { return uint64_t(std::max<int64_t>(m_peak.load(), 0)); }
    bool over_limit() const { return m_refused.load(); }

private:
    EmbreeDevice() = default;
    static void on_error(void* user, RTCError code, const char* message);
    static bool on_memory(void* user, ssize_t bytes, bool post);

    RTCDevice m_device = nullptr; // owned: released in the destructor
    mutable std::mutex m_mutex;
    std::string m_error;
    std::atomic<uint64_t> m_limit{0};
    std::atomic<int64_t> m_bytes{0}, m_peak{0};
    std::atomic<bool> m_refused{false};
};

// One committed Embree scene holding one triangle geometry per mesh; the
// geometry ID of mesh k is k.
class EmbreeScene {
public:
    // Fails with the first error Embree reported.
    static Expected<std::unique_ptr<EmbreeScene>>
    create(std::shared_ptr<EmbreeDevice> device, const Scene& scene);
    ~EmbreeScene();
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;

    RTCScene handle() const { return m_scene; }

private:
    EmbreeScene() = default;

    // What the alpha filter of a MASK or BLEND mesh's geometry looks at
    struct Masked {
        const Scene* scene;
        const Mesh* mesh;
        bool blend; // BLEND: the filter draws a number for each ray and triangle
    };
    static void alpha_filter(const RTCFilterFunctionNArguments* args);

    std::shared_ptr<EmbreeDevice> m_device; // kept alive while the scene lives
    RTCScene m_scene = nullptr;             // owned: released in the destructor
    std::vector<Masked> m_masked;           // one per mesh, sized once (pointers to it)
};

} // namespace pixent
