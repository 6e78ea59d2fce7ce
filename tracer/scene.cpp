// Scene helpers: texture lookup, emitter query and the camera for a scene without one.
#include "tracer/scene.h"

#include <algorithm>
#include <cmath>

namespace pixent {

namespace {

// Channels the texture lacks read as 0, alpha as 1
Imath::V4f texel(const Texture& t, int x, int y) {
    const float* p =
        &t.texels[(size_t(y) * size_t(t.width) + size_t(x)) * size_t(t.channels)];
    Imath::V4f v(0, 0, 0, 1);
    for (int c = 0; c < std::min(t.channels, 4); ++c)
        v[c] = p[c];
    return v;
}

int wrap(long long i, long long n) {
    const long long r = i % n;
    return int(r < 0 ? r + n : r);
}

// The two texels a bilinear lookup blends along one axis, and the weight of the second
struct Taps {
    int first, second;
    float weight;
};

Taps taps(float coordinate, int n, Texture::Wrap mode) {
    // Reduce to one period (two for mirroring) so that large coordinates keep their
    // fraction and the integer conversion below cannot overflow
    double c = std::isfinite(coordinate) ? coordinate : 0.0;
    switch (mode) {
    case Texture::Wrap::Repeat:
        c -= std::floor(c);
        break;
    case Texture::Wrap::MirroredRepeat:
        c -= 2 * std::floor(c / 2);
        break;
    case Texture::Wrap::ClampToEdge:
        c = std::clamp(c, -1.0, 2.0);
        break;
    }
    // Texel centres sit at half-integer positions
    const double x = c * n - 0.5;
    const double x0 = std::floor(x);
    auto index = [&](long long i) {
        switch (mode) {
        case Texture::Wrap::Repeat:
            return wrap(i, n);
        case Texture::Wrap::ClampToEdge:
            return int(std::clamp<long long>(i, 0, n - 1));
        case Texture::Wrap::MirroredRepeat: {
            const int m = wrap(i, 2LL * n);
            return m >= n ? 2 * n - 1 - m : m;
        }
        }
        return 0;
    };
    return {index((long long)x0), index((long long)x0 + 1), float(x - x0)};
}

} // namespace

UvTransform UvTransform::from_offset_rotation_scale(const Imath::V2f& offset,
                                                    float rotation,
                                                    const Imath::V2f& scale) {
    // KHR_texture_transform: matrix = translation * rotation * scale. The rotation
    // turns the UVs counter-clockwise as the extension's prose says, in glTF's UV space,
    // where v points down: u' = cos u + sin v, v' = -sin u + cos v. That is what
    // Babylon.js, three.js, Blender and the TextureTransformTest sample model agree on;
    // the GLSL listing in the extension has the opposite sign (glTF issue 1563).
    UvTransform t;
    const float c = std::cos(rotation), s = std::sin(rotation);
    t.a = c * scale.x;
    t.b = s * scale.y;
    t.c = offset.x;
    t.d = -s * scale.x;
    t.e = c * scale.y;
    t.f = offset.y;
    t.identity = t.a == 1 && t.b == 0 && t.c == 0 && t.d == 0 && t.e == 1 && t.f == 0;
    return t;
}

bool make_tangents(Mesh& mesh, int set) {
    const std::vector<Imath::V2f>& uvs = set == 1 ? mesh.uvs1 : mesh.uvs;
    const size_t n = mesh.positions.size();
    if (uvs.size() != n || mesh.normals.size() != n)
        return false;
    std::vector<Imath::V3f> t(n, Imath::V3f(0)), b(n, Imath::V3f(0));
    for (size_t f = 0; f + 2 < mesh.indices.size(); f += 3) {
        const uint32_t i0 = mesh.indices[f], i1 = mesh.indices[f + 1],
                       i2 = mesh.indices[f + 2];
        // e1 = du1 T + dv1 B, e2 = du2 T + dv2 B, solved for T and B
        const Imath::V3f e1 = mesh.positions[i1] - mesh.positions[i0],
                         e2 = mesh.positions[i2] - mesh.positions[i0];
        const Imath::V2f d1 = uvs[i1] - uvs[i0], d2 = uvs[i2] - uvs[i0];
        const float det = d1.x * d2.y - d2.x * d1.y;
        if (!(std::abs(det) > 0))
            continue;
        const Imath::V3f tf = (e1 * d2.y - e2 * d1.y) / det,
                         bf = (e2 * d1.x - e1 * d2.x) / det;
        for (uint32_t i : {i0, i1, i2}) {
            t[i] += tf;
            b[i] += bf;
        }
    }
    mesh.tangents.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const Imath::V3f& nn = mesh.normals[i];
        Imath::V3f tt = t[i] - nn * nn.dot(t[i]);
        if (!(tt.length2() > 0)) {
            // No uv gradient here: any direction across the normal
            tt = std::abs(nn.x) < 0.9f ? Imath::V3f(1, 0, 0).cross(nn)
                                       : Imath::V3f(0, 1, 0).cross(nn);
        }
        tt.normalize();
        // glTF's v runs down the image and a normal map's +Y up it: the bitangent the
        // map means is -dP/dv
        const float w = nn.cross(tt).dot(b[i]) > 0 ? -1.0f : 1.0f;
        mesh.tangents[i] = Imath::V4f(tt.x, tt.y, tt.z, w);
    }
    return true;
}

Imath::V3f mapped_normal(const Imath::V3f& normal, const Imath::V4f& tangent,
                         const Imath::V3f& n) {
    Imath::V3f t(tangent.x, tangent.y, tangent.z);
    t -= normal * normal.dot(t); // interpolated tangents drift off the normal's plane
    const float lt = t.length();
    if (!(lt > 0))
        return normal;
    t /= lt;
    const Imath::V3f b = normal.cross(t) * (tangent.w < 0 ? -1.0f : 1.0f);
    const Imath::V3f m = t * n.x + b * n.y + normal * n.z;
    const float lm = m.length();
    return lm > 0 && std::isfinite(lm) ? m / lm : normal;
}

bool passes_through(const Scene& scene, const Mesh& mesh, uint32_t tri, float u, float v,
                    float xi) {
    if (mesh.material < 0 || size_t(mesh.material) >= scene.materials.size())
        return false;
    const Material& m = scene.materials[size_t(mesh.material)];
    if (m.alpha_mode == Material::AlphaMode::Opaque)
        return false;
    float alpha = m.base_alpha;
    if (m.base_colour_texture >= 0 &&
        size_t(m.base_colour_texture) < scene.textures.size()) {
        const Imath::V2f uv =
            texture_coordinates(mesh, tri, m.base_colour_uv.set, 1.0f - u - v, u, v);
        alpha *= sample_texture(scene.textures[size_t(m.base_colour_texture)],
                                m.base_colour_uv.apply(uv))
                     .w;
    }
    if (mesh.alphas.size() == mesh.positions.size()) {
        const uint32_t* i = &mesh.indices[3 * size_t(tri)];
        alpha *= mesh.alphas[i[0]] * (1.0f - u - v) + mesh.alphas[i[1]] * u +
                 mesh.alphas[i[2]] * v;
    }
    return m.alpha_mode == Material::AlphaMode::Mask ? alpha < m.alpha_cutoff
                                                     : xi >= alpha;
}

Imath::V4f sample_texture(const Texture& t, Imath::V2f uv) {
    if (t.width <= 0 || t.height <= 0 || t.channels <= 0 ||
        t.texels.size() < size_t(t.width) * size_t(t.height) * size_t(t.channels))
        return Imath::V4f(0, 0, 0, 1);
    const Taps u = taps(uv.x, t.width, t.wrap_s), v = taps(uv.y, t.height, t.wrap_t);
    const Imath::V4f top = texel(t, u.first, v.first) * (1 - u.weight) +
                           texel(t, u.second, v.first) * u.weight;
    const Imath::V4f bottom = texel(t, u.first, v.second) * (1 - u.weight) +
                              texel(t, u.second, v.second) * u.weight;
    return top * (1 - v.weight) + bottom * v.weight;
}

bool Scene::has_emitters() const {
    for (const Mesh& mesh : meshes) {
        if (mesh.material < 0 || size_t(mesh.material) >= materials.size())
            continue;
        const Imath::V3f& e = materials[size_t(mesh.material)].emissive;
        if (e.x > 0 || e.y > 0 || e.z > 0)
            return true;
    }
    return false;
}

Camera default_camera(const Imath::Box3f& bounds, float aspect) {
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
    const float half =
        std::min(camera.yfov / 2, std::atan(a * std::tan(camera.yfov / 2)));
    const float distance = radius / std::sin(half);
    camera.camera_to_world.makeIdentity();
    camera.camera_to_world.setTranslation(centre + Imath::V3f(0, 0, distance));
    camera.znear = std::max(0.5f * (distance - radius), 1e-4f * distance);
    return camera;
}

} // namespace pixent
