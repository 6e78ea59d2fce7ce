// Scene helpers: texture lookup, emitter query and the camera for a scene without one.
#include "tracer/scene.h"

#include <algorithm>
#include <cmath>

namespace pixent {

namespace {

// Channels the texture lacks read as 0, alpha as 1
Imath::V4f texel(const Texture& t, int x, int y)
{
    const float* p = &t.texels[(size_t(y) * size_t(t.width) + size_t(x)) * size_t(t.channels)];
    Imath::V4f v(0, 0, 0, 1);
    for (int c = 0; c < std::min(t.channels, 4); ++c)
        v[c] = p[c];
    return v;
}

int wrap(long long i, int n)
{
    const long long r = i % n;
    return int(r < 0 ? r + n : r);
}

}  // namespace

Imath::V4f sample_texture(const Texture& t, Imath::V2f uv)
{
    if (t.width <= 0 || t.height <= 0 || t.channels <= 0
        || t.texels.size() < size_t(t.width) * size_t(t.height) * size_t(t.channels))
        return Imath::V4f(0, 0, 0, 1);
    // Texel centres sit at half-integer positions; reduce to one period first so that
    // large uv values keep their fraction
    double u = std::isfinite(uv.x) ? uv.x - std::floor(uv.x) : 0.0;
    double v = std::isfinite(uv.y) ? uv.y - std::floor(uv.y) : 0.0;
    const double x = u * t.width - 0.5, y = v * t.height - 0.5;
    const double x0 = std::floor(x), y0 = std::floor(y);
    const float fx = float(x - x0), fy = float(y - y0);
    const int ix0 = wrap((long long)x0, t.width), ix1 = wrap((long long)x0 + 1, t.width);
    const int iy0 = wrap((long long)y0, t.height), iy1 = wrap((long long)y0 + 1, t.height);
    const Imath::V4f top = texel(t, ix0, iy0) * (1 - fx) + texel(t, ix1, iy0) * fx;
    const Imath::V4f bottom = texel(t, ix0, iy1) * (1 - fx) + texel(t, ix1, iy1) * fx;
    return top * (1 - fy) + bottom * fy;
}

bool Scene::has_emitters() const
{
    for (const Mesh& mesh : meshes) {
        if (mesh.material < 0 || size_t(mesh.material) >= materials.size())
            continue;
        const Imath::V3f& e = materials[size_t(mesh.material)].emissive;
        if (e.x > 0 || e.y > 0 || e.z > 0)
            return true;
    }
    return false;
}

Camera default_camera(const Imath::Box3f& bounds, float aspect)
{
    Camera camera;
    camera.name = "default";
    camera.aspect = aspect;
    Imath::V3f centre(0);
    float radius = 1;
    if (!bounds.isEmpty()) {
        centre = bounds.center();
        radius = 0.5f * bounds.size().length();
        if (!(radius > 0))
            radius = 1;
    }
    // The bounding sphere fits inside the narrower of the vertical and horizontal fields
    const float a = aspect > 0 ? aspect : 1;
    const float half = std::min(camera.yfov / 2, std::atan(a * std::tan(camera.yfov / 2)));
    const float distance = radius / std::sin(half);
    camera.camera_to_world.makeIdentity();
    camera.camera_to_world.setTranslation(centre + Imath::V3f(0, 0, distance));
    camera.znear = std::max(0.5f * (distance - radius), 1e-4f * distance);
    return camera;
}

}  // namespace pixent
