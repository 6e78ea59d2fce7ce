// Accessor decoding for the glTF loader: component types, normalisation, byteStride,
// sparse substitution. Bounds were checked by validate_model; they are re-checked here
// because decoding must never read outside a buffer.
#include "tracer/gltf/loader.h"

#include <algorithm>
#include <cstring>
#include <limits>

namespace pixent::gltf {

Status MemoryBudget::reserve(uint64_t count, uint64_t size, const std::string& what) {
    if (m_limit == 0)
        return {};
    uint64_t bytes = 0;
    if (__builtin_mul_overflow(count, size, &bytes) ||
        bytes > m_limit - std::min(m_used, m_limit))
        return Error{what + ": needs " + std::to_string(count) + " x " +
                     std::to_string(size) + " bytes, more than max_memory (" +
                     std::to_string(m_limit) + " bytes, " + std::to_string(m_used) +
                     " already used)"};
    m_used += bytes;
    return {};
}

std::string label(const char* kind, int index, const std::string& name) {
    std::string s = std::string(kind) + " " + std::to_string(index);
    if (!name.empty())
        s += " ('" + name + "')";
    return s;
}

namespace {

// Normalised integers map to [0,1] (unsigned) or [-1,1] (signed), glTF 2.0 section 3.11
template <typename T>
float to_float(T v, bool normalized) {
    if constexpr (std::is_floating_point_v<T>) {
        return float(v);
    } else {
        if (!normalized)
            return float(v);
        constexpr float max = float(std::numeric_limits<T>::max());
        return std::is_signed_v<T> ? std::max(float(v) / max, -1.0f) : float(v) / max;
    }
}

template <typename T>
void convert(const unsigned char* base, size_t stride, size_t count, int components,
             bool normalized, float* out) {
    for (size_t i = 0; i < count; ++i) {
        const unsigned char* e = base + i * stride;
        for (int c = 0; c < components; ++c) {
            T v;
            std::memcpy(&v, e + size_t(c) * sizeof(T), sizeof(T));
            out[i * components + c] = to_float(v, normalized);
        }
    }
}

bool convert_any(int component_type, const unsigned char* base, size_t stride,
                 size_t count, int components, bool normalized, float* out) {
    switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
        convert<float>(base, stride, count, components, normalized, out);
        return true;
    case TINYGLTF_COMPONENT_TYPE_BYTE:
        convert<int8_t>(base, stride, count, components, normalized, out);
        return true;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        convert<uint8_t>(base, stride, count, components, normalized, out);
        return true;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
        convert<int16_t>(base, stride, count, components, normalized, out);
        return true;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
        convert<uint16_t>(base, stride, count, components, normalized, out);
        return true;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
        convert<uint32_t>(base, stride, count, components, normalized, out);
        return true;
    default:
        return false;
    }
}

template <typename T>
void convert_indices(const unsigned char* base, size_t stride, size_t count,
                     uint32_t* out) {
    for (size_t i = 0; i < count; ++i) {
        T v;
        std::memcpy(&v, base + i * stride, sizeof(T));
        out[i] = uint32_t(v);
    }
}

bool convert_indices_any(int component_type, const unsigned char* base, size_t stride,
                         size_t count, uint32_t* out) {
    switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        convert_indices<uint8_t>(base, stride, count, out);
        return true;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
        convert_indices<uint16_t>(base, stride, count, out);
        return true;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
        convert_indices<uint32_t>(base, stride, count, out);
        return true;
    default:
        return false;
    }
}

// The bytes of `count` elements of `element_size` at `offset` in bufferView `view`, with
// their stride (0 in the bufferView = tightly packed); an error when outside.
Expected<const unsigned char*> locate(const tinygltf::Model& model, int view,
                                      size_t offset, size_t count, size_t element_size,
                                      size_t& stride, const std::string& what) {
    if (view < 0 || size_t(view) >= model.bufferViews.size())
        return Error{what + ": bufferView " + std::to_string(view) + " does not exist"};
    const tinygltf::BufferView& bv = model.bufferViews[size_t(view)];
    if (bv.buffer < 0 || size_t(bv.buffer) >= model.buffers.size())
        return Error{label("bufferView", view, bv.name) + ": buffer " +
                     std::to_string(bv.buffer) + " does not exist"};
    const std::vector<unsigned char>& data = model.buffers[size_t(bv.buffer)].data;
    if (bv.byteLength > data.size() || bv.byteOffset > data.size() - bv.byteLength)
        return Error{label("bufferView", view, bv.name) + ": bytes " +
                     std::to_string(bv.byteOffset) + " to " +
                     std::to_string(bv.byteOffset + bv.byteLength) +
                     " exceed its buffer of " + std::to_string(data.size()) + " bytes"};
    stride = bv.byteStride != 0 ? bv.byteStride : element_size;
    if (stride < element_size)
        return Error{what + ": byteStride " + std::to_string(stride) + " of bufferView " +
                     std::to_string(view) + " is less than the element size " +
                     std::to_string(element_size)};
    // offset + (count - 1) * stride + element_size <= byteLength, without overflow
    const size_t length = bv.byteLength;
    if (count > 0 && (offset > length || element_size > length - offset ||
                      (count - 1) > (length - offset - element_size) / stride))
        return Error{what + ": " + std::to_string(count) + " elements of " +
                     std::to_string(element_size) + " bytes (stride " +
                     std::to_string(stride) + ", offset " + std::to_string(offset) +
                     ") exceed bufferView " + std::to_string(view) + " of " +
                     std::to_string(length) + " bytes"};
    return data.data() + bv.byteOffset + offset;
}

} // namespace

Expected<std::span<const unsigned char>>
buffer_view_bytes(const tinygltf::Model& model, int view, const std::string& what) {
    size_t stride = 0;
    Expected<const unsigned char*> data = locate(model, view, 0, 0, 1, stride, what);
    if (!data)
        return Error{data.error()};
    return std::span<const unsigned char>(*data,
                                          model.bufferViews[size_t(view)].byteLength);
}

Status read_float_accessor(const tinygltf::Model& model, int index, int components,
                           std::vector<float>& out, MemoryBudget& budget) {
    if (index < 0 || size_t(index) >= model.accessors.size())
        return Error{"accessor " + std::to_string(index) + " does not exist"};
    const tinygltf::Accessor& a = model.accessors[size_t(index)];
    const std::string what = label("accessor", index, a.name);
    const int n = tinygltf::GetNumComponentsInType(uint32_t(a.type));
    const int size = tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType));
    if (n != components || size <= 0)
        return Error{what + ": expected " + std::to_string(components) +
                     " components per element, the accessor has type " +
                     std::to_string(a.type) + " and componentType " +
                     std::to_string(a.componentType)};
    if (Status s = budget.reserve(a.count, uint64_t(components) * sizeof(float), what);
        !s)
        return s;
    out.assign(a.count * size_t(components), 0.0f);
    const size_t element_size = size_t(n) * size_t(size);
    if (a.bufferView >= 0) {
        size_t stride = 0;
        Expected<const unsigned char*> base = locate(model, a.bufferView, a.byteOffset,
                                                     a.count, element_size, stride, what);
        if (!base)
            return Error{base.error()};
        convert_any(a.componentType, *base, stride, a.count, n, a.normalized, out.data());
    }
    if (a.sparse.isSparse) {
        const size_t count = size_t(std::max(a.sparse.count, 0));
        const int index_size =
            tinygltf::GetComponentSizeInBytes(uint32_t(a.sparse.indices.componentType));
        if (a.sparse.count < 1 || index_size <= 0 || a.sparse.indices.byteOffset < 0 ||
            a.sparse.values.byteOffset < 0 || count > a.count)
            return Error{what + ": invalid sparse count, offsets or index type"};
        std::vector<uint32_t> where(count);
        std::vector<float> values(count * size_t(n));
        size_t stride = 0;
        Expected<const unsigned char*> ib = locate(
            model, a.sparse.indices.bufferView, size_t(a.sparse.indices.byteOffset),
            count, size_t(index_size), stride, what + " sparse indices");
        if (!ib)
            return Error{ib.error()};
        convert_indices_any(a.sparse.indices.componentType, *ib, size_t(index_size),
                            count, where.data());
        Expected<const unsigned char*> vb =
            locate(model, a.sparse.values.bufferView, size_t(a.sparse.values.byteOffset),
                   count, element_size, stride, what + " sparse values");
        if (!vb)
            return Error{vb.error()};
        convert_any(a.componentType, *vb, element_size, count, n, a.normalized,
                    values.data());
        for (size_t i = 0; i < count; ++i) {
            if (where[i] >= a.count)
                return Error{what + ": sparse index " + std::to_string(where[i]) +
                             " out of range (" + std::to_string(a.count) + " elements)"};
            std::copy_n(values.data() + i * size_t(n), n,
                        out.data() + size_t(where[i]) * size_t(n));
        }
    }
    return {};
}

Status read_index_accessor(const tinygltf::Model& model, int index,
                           std::vector<uint32_t>& out, MemoryBudget& budget) {
    if (index < 0 || size_t(index) >= model.accessors.size())
        return Error{"accessor " + std::to_string(index) + " does not exist"};
    const tinygltf::Accessor& a = model.accessors[size_t(index)];
    const std::string what = label("accessor", index, a.name);
    const int size = tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType));
    if (a.type != TINYGLTF_TYPE_SCALAR ||
        (a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
         a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
         a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
        return Error{what + ": indices must be unsigned byte, short or int scalars"};
    if (a.sparse.isSparse || a.bufferView < 0) {
        // Rare for indices; decode through the float path, exact below 2^24
        std::vector<float> values;
        if (Status s = read_float_accessor(model, index, 1, values, budget); !s)
            return s;
        out.resize(values.size());
        for (size_t i = 0; i < values.size(); ++i)
            out[i] = uint32_t(values[i]);
        return {};
    }
    if (Status s = budget.reserve(a.count, sizeof(uint32_t), what); !s)
        return s;
    size_t stride = 0;
    Expected<const unsigned char*> base =
        locate(model, a.bufferView, a.byteOffset, a.count, size_t(size), stride, what);
    if (!base)
        return Error{base.error()};
    out.resize(a.count);
    convert_indices_any(a.componentType, *base, stride, a.count, out.data());
    return {};
}

} // namespace pixent::gltf
