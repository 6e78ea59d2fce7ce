// RAII owners of the Embree 3 device and scene.
//
// The device registers one error callback when it is created (as Embree's
// tutorials/minimal does); it keeps the first error, so individual Embree
// calls need no checks and the owner reports the error once.
#pragma once

#include "sampler/core/expected.h"
#include "tracer/scene.h"

#include <embree3/rtcore.h>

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

private:
    EmbreeDevice() = default;
    static void on_error(void* user, RTCError code, const char* message);

    RTCDevice m_device = nullptr; // owned: released in the destructor
    mutable std::mutex m_mutex;
    std::string m_error;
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
