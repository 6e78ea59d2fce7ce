// The camera as the renderer uses it: pixel -> world-space ray, and the
// matrices the deep file records.
#pragma once

#include "sampler/core/expected.h"
#include "tracer/scene.h"

#include <string>

namespace pixent {

// Pixel (x, y) with offset u in [0,1)^2 maps to the camera-space direction
// ((2(x+u.x)/W - 1) t a, (1 - 2(y+u.y)/H) t, -1), t = tan(yfov/2), a = W/H:
// row 0 is the top, pixels are square, the box filter covers one pixel.
class ViewCamera {
public:
    ViewCamera(const Camera& camera, int width, int height);

    void generate(int x, int y, const Imath::V2f& u, Imath::V3f& origin,
                  Imath::V3f& dir) const;
    const Imath::V3f& origin() const { return m_origin; }
    const Imath::V3f& forward() const { return m_forward; } // unit view axis, world space
    // Row-vector matrices (p * M), as OpenEXR's worldToCamera / worldToNDC.
    Imath::M44f world_to_camera() const;
    Imath::M44f world_to_ndc() const;
    const Camera& camera() const { return m_camera; }

private:
    Camera m_camera;
    int m_width, m_height;
    float m_tan_half, m_aspect;
    Imath::V3f m_origin, m_forward;
};

// The camera named by `spec`: "" = the scene's first camera (or
// default_camera when it has none), a number = that index, else a name. The message
// names no file: the caller names the scene.
Expected<Camera> select_camera(const Scene& scene, const std::string& spec, float aspect);

} // namespace pixent
