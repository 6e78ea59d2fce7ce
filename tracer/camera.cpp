#include "tracer/camera.h"

#include <charconv>
#include <cmath>

namespace pixent {

ViewCamera::ViewCamera(const Camera& camera, int width, int height)
    : m_camera(camera), m_width(width), m_height(height),
      m_tan_half(std::tan(0.5f * camera.yfov)), m_aspect(float(width) / float(height)) {
    camera.camera_to_world.multVecMatrix(Imath::V3f(0, 0, 0), m_origin);
    camera.camera_to_world.multDirMatrix(Imath::V3f(0, 0, -1), m_forward);
    m_forward.normalize();
}

void ViewCamera::generate(int x, int y, const Imath::V2f& u, Imath::V3f& origin,
                          Imath::V3f& dir) const {
    const float sx =
        (2.0f * (float(x) + u.x) / float(m_width) - 1.0f) * m_tan_half * m_aspect;
    const float sy = (1.0f - 2.0f * (float(y) + u.y) / float(m_height)) * m_tan_half;
    m_camera.camera_to_world.multDirMatrix(Imath::V3f(sx, sy, -1.0f), dir);
    dir.normalize();
    origin = m_origin;
}

Imath::M44f ViewCamera::world_to_camera() const {
    return m_camera.camera_to_world.inverse();
}

Imath::M44f ViewCamera::world_to_ndc() const {
    // OpenGL-style perspective, row-vector form: x_ndc = x / (-z t a),
    // y_ndc = y / (-z t), z from znear (-1) to a far plane at 1e6 (1).
    const float n = std::max(1e-6f, m_camera.znear), f = 1e6f;
    Imath::M44f p(0.0f);
    p[0][0] = 1.0f / (m_tan_half * m_aspect);
    p[1][1] = 1.0f / m_tan_half;
    p[2][2] = -(f + n) / (f - n);
    p[2][3] = -1.0f;
    p[3][2] = -2.0f * f * n / (f - n);
    return world_to_camera() * p;
}

Expected<Camera> select_camera(const Scene& scene, const std::string& spec,
                               float aspect) {
    if (spec.empty()) {
        if (!scene.cameras.empty())
            return scene.cameras.front();
        return default_camera(scene.bounds, aspect);
    }
    int index = -1;
    auto [end, ec] = std::from_chars(spec.data(), spec.data() + spec.size(), index);
    if (ec == std::errc() && end == spec.data() + spec.size()) {
        if (index < 0 || size_t(index) >= scene.cameras.size()) {
            const size_t n = scene.cameras.size();
            std::string has = "the scene has " + std::to_string(n) +
                              " perspective camera" + (n == 1 ? "" : "s");
            if (n > 0)
                has += ", 0 to " + std::to_string(n - 1);
            if (scene.skipped_cameras > 0)
                has += ", and " + std::to_string(scene.skipped_cameras) +
                       " orthographic, not supported";
            return Error{"no camera " + spec + " (" + has + ")"};
        }
        return scene.cameras[size_t(index)];
    }
    for (const Camera& c : scene.cameras)
        if (c.name == spec)
            return c;
    return Error{"no camera named '" + spec + "'"};
}

} // namespace pixent
