#!/usr/bin/env python3
"""Write pixent's own glTF 2.0 scenes, then check them.

Usage: make_scenes.py [--check] [--out DIR]

Writes DIR/cornell-box/, DIR/critical/, DIR/glossy/, DIR/small-light/ and
DIR/window/, each
holding NAME.gltf + NAME.bin (DIR defaults to the data/ folder this script
lives in). The output is a pure function of this file: running it twice gives
the same bytes.

  --check    write nothing; rebuild the scenes in memory, check the files on
             disk, and fail unless they are byte-identical to the rebuild
  --out DIR  write the scene folders under DIR
  --quiet    print nothing but errors

Example:
  python3 data/tools/make_scenes.py            # regenerate and validate
  python3 data/tools/make_scenes.py --check    # CI: files are up to date

Only the Python standard library is used. Every file is written to a
temporary name in its folder and renamed when complete.
"""

import argparse
import json
import math
import os
import re
import struct
import sys

PROG = "make_scenes.py"

# glTF component types and accessor element sizes
FLOAT = 5126
UNSIGNED_SHORT = 5123
ARRAY_BUFFER = 34962
ELEMENT_ARRAY_BUFFER = 34963
TRIANGLES = 4
COMPONENT_SIZE = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
COMPONENT_COUNT = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
EMISSIVE_STRENGTH = "KHR_materials_emissive_strength"


class SceneError(Exception):
    """A scene that fails a check: the message names the element."""


# ---------------------------------------------------------------------------
# Float32 values and small vector algebra


def f32(v):
    """The float32 nearest to v, as a Python float (and never -0.0)."""
    return struct.unpack("<f", struct.pack("<f", v + 0.0))[0] + 0.0


def f32_decimal(v):
    """The shortest decimal that parses back to the float32 of v.

    Accessor min/max must equal the stored float32 values exactly; writing the
    shortest round-tripping decimal keeps them exact and readable."""
    x = f32(v)
    for digits in range(1, 10):
        d = float("%.*g" % (digits, x))
        if f32(d) == x:
            return d + 0.0
    raise AssertionError("no float32 decimal for %r" % v)


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def length(a):
    return math.sqrt(dot(a, a))


def normalize(a):
    n = length(a)
    return (a[0] / n, a[1] / n, a[2] / n)


def centroid(points):
    s = (0.0, 0.0, 0.0)
    for p in points:
        s = add(s, p)
    return scale(s, 1.0 / len(points))


def quat_rotate(q, v):
    """Rotate v by the unit quaternion q = (x, y, z, w), glTF's order."""
    u = (q[0], q[1], q[2])
    w = q[3]
    t = scale(cross(u, v), 2.0)
    return add(add(v, scale(t, w)), cross(u, t))


# ---------------------------------------------------------------------------
# Triangle meshes: lists of positions, normals and triangles (index triples)


class Mesh:
    def __init__(self, name, material):
        self.name = name
        self.material = material
        self.positions = []
        self.normals = []
        self.triangles = []

    def add_flat_quad(self, corners):
        """A quad whose corners run counter-clockwise seen from its front.

        A planar quad shares its 4 vertices between its 2 triangles; a quad
        that is not planar (the Cornell box's red wall is twisted by 3.2 mm)
        gets 3 vertices per triangle, so each triangle keeps its own flat
        normal."""
        a, b, c, d = corners
        n0 = normalize(cross(sub(b, a), sub(c, a)))
        n1 = normalize(cross(sub(c, a), sub(d, a)))
        base = len(self.positions)
        if dot(n0, n1) > 1.0 - 1e-12:
            n = normalize(add(n0, n1))
            self.positions += [a, b, c, d]
            self.normals += [n, n, n, n]
            self.triangles += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
        else:
            self.positions += [a, b, c, a, c, d]
            self.normals += [n0, n0, n0, n1, n1, n1]
            self.triangles += [(base, base + 1, base + 2), (base + 3, base + 4, base + 5)]

    def add_box(self, center, axes, half):
        """A closed box: orthonormal right-handed axes (e0 x e1 = e2), half sizes."""
        e0, e1, e2 = axes
        h0, h1, h2 = half
        # each face: outward axis u with half size, in-plane s, t with s x t = u
        faces = [
            (e0, h0, e1, h1, e2, h2),
            (scale(e0, -1), h0, e2, h2, e1, h1),
            (e1, h1, e2, h2, e0, h0),
            (scale(e1, -1), h1, e0, h0, e2, h2),
            (e2, h2, e0, h0, e1, h1),
            (scale(e2, -1), h2, e1, h1, e0, h0),
        ]
        for u, hu, s, hs, t, ht in faces:
            c = add(center, scale(u, hu))
            self.add_flat_quad([
                add(c, add(scale(s, -hs), scale(t, -ht))),
                add(c, add(scale(s, hs), scale(t, -ht))),
                add(c, add(scale(s, hs), scale(t, ht))),
                add(c, add(scale(s, -hs), scale(t, ht))),
            ])

    def add_uv_sphere(self, center, radius, segments, rings):
        """A UV sphere with smooth normals; the seam column is duplicated and
        each pole has one vertex per segment, so no triangle is degenerate."""
        base = len(self.positions)
        for i in range(rings + 1):
            theta = math.pi * i / rings
            for j in range(segments + 1):
                phi = 2.0 * math.pi * (j % segments) / segments
                n = (math.sin(theta) * math.cos(phi), math.cos(theta),
                     -math.sin(theta) * math.sin(phi))
                if i == 0 or i == rings:
                    n = (0.0, math.cos(theta), 0.0)
                self.positions.append(add(center, scale(n, radius)))
                self.normals.append(n)
        row = segments + 1
        for i in range(rings):
            for j in range(segments):
                a = base + i * row + j
                b = a + row
                if i != 0:
                    self.triangles.append((a, b, a + 1))
                if i != rings - 1:
                    self.triangles.append((a + 1, b, b + 1))


def yaw_axes(angle):
    """Box axes turned by angle (radians) about +y."""
    c, s = math.cos(angle), math.sin(angle)
    return ((c, 0.0, -s), (0.0, 1.0, 0.0), (s, 0.0, c))


def beam_axes(p, q):
    """Box axes whose e2 runs from p to q."""
    e2 = normalize(sub(q, p))
    ref = (0.0, 1.0, 0.0) if abs(e2[1]) < 0.9 else (1.0, 0.0, 0.0)
    e0 = normalize(cross(ref, e2))
    return (e0, cross(e2, e0), e2)


def add_beam(mesh, p, q, width):
    """A square-section rod of side width from p to q."""
    mesh.add_box(centroid([p, q]), beam_axes(p, q), (width / 2, width / 2, length(sub(q, p)) / 2))


# ---------------------------------------------------------------------------
# glTF writer


def pbr_material(name, base_colour, metallic=0.0, roughness=1.0, emissive=None,
                 strength=None):
    m = {
        "name": name,
        "pbrMetallicRoughness": {
            "baseColorFactor": [base_colour[0], base_colour[1], base_colour[2], 1.0],
            "metallicFactor": metallic,
            "roughnessFactor": roughness,
        },
    }
    if emissive is not None:
        m["emissiveFactor"] = list(emissive)
    if strength is not None:
        m["extensions"] = {EMISSIVE_STRENGTH: {"emissiveStrength": strength}}
    return m


class GltfBuilder:
    def __init__(self, stem, scene_name):
        self.stem = stem
        self.bin = bytearray()
        self.doc = {
            "asset": {"version": "2.0", "generator": "pixent data/tools/make_scenes.py"},
            "scene": 0,
            "scenes": [{"name": scene_name, "nodes": []}],
            "nodes": [],
            "meshes": [],
            "materials": [],
            "cameras": [],
            "accessors": [],
            "bufferViews": [],
            "buffers": [],
        }

    def add_material(self, material):
        self.doc["materials"].append(material)
        if EMISSIVE_STRENGTH in material.get("extensions", {}):
            self.doc["extensionsUsed"] = [EMISSIVE_STRENGTH]
        return len(self.doc["materials"]) - 1

    def _view(self, data, target):
        # every bufferView starts on a 4-byte boundary
        while len(self.bin) % 4:
            self.bin.append(0)
        self.doc["bufferViews"].append({
            "buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data), "target": target,
        })
        self.bin += data
        return len(self.doc["bufferViews"]) - 1

    def _vec3_accessor(self, values, with_bounds):
        values = [tuple(f32(c) for c in v) for v in values]
        data = b"".join(struct.pack("<3f", *v) for v in values)
        acc = {"bufferView": self._view(data, ARRAY_BUFFER), "componentType": FLOAT,
               "count": len(values), "type": "VEC3"}
        if with_bounds:
            acc["min"] = [f32_decimal(min(v[k] for v in values)) for k in range(3)]
            acc["max"] = [f32_decimal(max(v[k] for v in values)) for k in range(3)]
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def add_mesh(self, mesh):
        """A mesh of one indexed triangle primitive, placed by an identity node."""
        if len(mesh.positions) > 65535:
            raise SceneError("mesh '%s': %d vertices do not fit u16 indices"
                             % (mesh.name, len(mesh.positions)))
        positions = self._vec3_accessor(mesh.positions, True)
        normals = self._vec3_accessor([normalize(n) for n in mesh.normals], False)
        flat = [i for t in mesh.triangles for i in t]
        view = self._view(struct.pack("<%dH" % len(flat), *flat), ELEMENT_ARRAY_BUFFER)
        self.doc["accessors"].append({"bufferView": view, "componentType": UNSIGNED_SHORT,
                                      "count": len(flat), "type": "SCALAR",
                                      "min": [min(flat)], "max": [max(flat)]})
        self.doc["meshes"].append({"name": mesh.name, "primitives": [{
            "attributes": {"POSITION": positions, "NORMAL": normals},
            "indices": len(self.doc["accessors"]) - 1,
            "material": mesh.material,
            "mode": TRIANGLES,
        }]})
        self._node({"name": mesh.name, "mesh": len(self.doc["meshes"]) - 1})

    def add_camera(self, name, yfov, translation, rotation=None, aspect=1.0, znear=0.01,
                   zfar=100.0):
        self.doc["cameras"].append({"name": name, "type": "perspective", "perspective": {
            "aspectRatio": aspect, "yfov": yfov, "znear": znear, "zfar": zfar}})
        node = {"name": name, "camera": len(self.doc["cameras"]) - 1,
                "translation": [f32_decimal(c) for c in translation]}
        if rotation is not None:
            node["rotation"] = [round(c, 9) + 0.0 for c in rotation]
        self._node(node)

    def _node(self, node):
        self.doc["nodes"].append(node)
        self.doc["scenes"][0]["nodes"].append(len(self.doc["nodes"]) - 1)

    def files(self):
        """The .gltf text and .bin bytes, deterministic."""
        while len(self.bin) % 4:
            self.bin.append(0)
        self.doc["buffers"] = [{"uri": self.stem + ".bin", "byteLength": len(self.bin)}]
        text = json.dumps(self.doc, indent=2, ensure_ascii=True, allow_nan=False)
        # Keep arrays of numbers on one line
        text = re.sub(r"\[\s+([-0-9.e, \n\"A-Za-z_]*?)\s+\]",
                      lambda m: "[" + ", ".join(x.strip() for x in m.group(1).split(",")) + "]",
                      text)
        return text.encode("ascii") + b"\n", bytes(self.bin)


# ---------------------------------------------------------------------------
# The Cornell box, from the Cornell University Program of Computer Graphics'
# "Cornell Box Data" (https://www.graphics.cornell.edu/online/box/data.html):
# millimetres, corners in the published order, the camera at (278, 273, -800)
# looking down +z with +y up. That frame is right-handed: seen from the camera,
# +x points left, so the red wall (x = 556) is on the left of the published
# images.
#
# glTF's camera looks down -z. Turning the box half a turn about the vertical
# line x = 278 mm, z = 0 ((x, y, z) -> (556 - x, y, -z)) puts the camera at
# (278, 273, 800) looking down -z with an identity rotation. A turn keeps the
# handedness, the winding and the picture: the red wall stays on the left.
# (Mirroring z alone would mirror the picture, red wall on the right.)

CORNELL_FLOOR = [(552.8, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 559.2), (549.6, 0.0, 559.2)]
CORNELL_CEILING = [(556.0, 548.8, 0.0), (556.0, 548.8, 559.2), (0.0, 548.8, 559.2),
                   (0.0, 548.8, 0.0)]
CORNELL_BACK_WALL = [(549.6, 0.0, 559.2), (0.0, 0.0, 559.2), (0.0, 548.8, 559.2),
                     (556.0, 548.8, 559.2)]
CORNELL_RIGHT_WALL = [(0.0, 0.0, 559.2), (0.0, 0.0, 0.0), (0.0, 548.8, 0.0),
                      (0.0, 548.8, 559.2)]
CORNELL_LEFT_WALL = [(552.8, 0.0, 0.0), (549.6, 0.0, 559.2), (556.0, 548.8, 559.2),
                     (556.0, 548.8, 0.0)]
CORNELL_SHORT_BLOCK = [
    [(130.0, 165.0, 65.0), (82.0, 165.0, 225.0), (240.0, 165.0, 272.0), (290.0, 165.0, 114.0)],
    [(290.0, 0.0, 114.0), (290.0, 165.0, 114.0), (240.0, 165.0, 272.0), (240.0, 0.0, 272.0)],
    [(130.0, 0.0, 65.0), (130.0, 165.0, 65.0), (290.0, 165.0, 114.0), (290.0, 0.0, 114.0)],
    [(82.0, 0.0, 225.0), (82.0, 165.0, 225.0), (130.0, 165.0, 65.0), (130.0, 0.0, 65.0)],
    [(240.0, 0.0, 272.0), (240.0, 165.0, 272.0), (82.0, 165.0, 225.0), (82.0, 0.0, 225.0)],
]
CORNELL_TALL_BLOCK = [
    [(423.0, 330.0, 247.0), (265.0, 330.0, 296.0), (314.0, 330.0, 456.0), (472.0, 330.0, 406.0)],
    [(423.0, 0.0, 247.0), (423.0, 330.0, 247.0), (472.0, 330.0, 406.0), (472.0, 0.0, 406.0)],
    [(472.0, 0.0, 406.0), (472.0, 330.0, 406.0), (314.0, 330.0, 456.0), (314.0, 0.0, 456.0)],
    [(314.0, 0.0, 456.0), (314.0, 330.0, 456.0), (265.0, 330.0, 296.0), (265.0, 0.0, 296.0)],
    [(265.0, 0.0, 296.0), (265.0, 330.0, 296.0), (423.0, 330.0, 247.0), (423.0, 0.0, 247.0)],
]
# The published light sits in the ceiling plane (y = 548.8); 0.1 mm lower it
# cannot tie with the ceiling in a ray cast.
CORNELL_LIGHT = [(343.0, 548.7, 227.0), (343.0, 548.7, 332.0), (213.0, 548.7, 332.0),
                 (213.0, 548.7, 227.0)]
CORNELL_CAMERA = (278.0, 273.0, -800.0)
# focal length 0.035 and film 0.025 x 0.025 (metres)
CORNELL_YFOV = 2.0 * math.atan(0.0125 / 0.035)
# Radiance (17, 12, 4) W/(m^2 sr), the usual RGB form of the measured spectrum:
# emissiveFactor * KHR_materials_emissive_strength.
CORNELL_LIGHT_STRENGTH = 17.0
CORNELL_LIGHT_FACTOR = (1.0, round(12.0 / 17.0, 6), round(4.0 / 17.0, 6))


def cornell_to_gltf(p):
    """Published millimetres to glTF metres, half a turn about x = 278, z = 0."""
    return ((556.0 - p[0]) * 0.001 + 0.0, p[1] * 0.001, -p[2] * 0.001 + 0.0)


def build_cornell_box():
    g = GltfBuilder("cornell-box", "cornell-box")
    white = g.add_material(pbr_material("white", (0.73, 0.73, 0.73)))
    red = g.add_material(pbr_material("red", (0.63, 0.065, 0.05)))
    green = g.add_material(pbr_material("green", (0.14, 0.45, 0.091)))
    # the light's diffuse reflectance is 0.78 in the published data
    light = g.add_material(pbr_material("light", (0.78, 0.78, 0.78),
                                        emissive=CORNELL_LIGHT_FACTOR,
                                        strength=CORNELL_LIGHT_STRENGTH))

    def quads(name, material, faces):
        mesh = Mesh(name, material)
        for face in faces:
            mesh.add_flat_quad([cornell_to_gltf(p) for p in face])
        g.add_mesh(mesh)

    quads("floor", white, [CORNELL_FLOOR])
    quads("ceiling", white, [CORNELL_CEILING])
    quads("back_wall", white, [CORNELL_BACK_WALL])
    quads("left_wall_red", red, [CORNELL_LEFT_WALL])
    quads("right_wall_green", green, [CORNELL_RIGHT_WALL])
    quads("short_block", white, CORNELL_SHORT_BLOCK)
    quads("tall_block", white, CORNELL_TALL_BLOCK)
    quads("light", light, [CORNELL_LIGHT])
    g.add_camera("camera", CORNELL_YFOV, cornell_to_gltf(CORNELL_CAMERA))
    return g


# ---------------------------------------------------------------------------
# The critical-areas scene: the places the paper's measures must find.
# Metres, +y up, the floor at y = 0.
#
# - strong edges: a white and a near-black box on a grey floor whose far edge
#   (6 m away) meets the empty background, where rays miss;
# - penumbrae: one 5 cm square light 1 m above the floor;
# - thin geometry: 5 mm poles, 3 mm wires (one of them diagonal) and a fence
#   of 10 mm slats with 10 mm gaps, about 3 pixels each at 512 x 512;
# - a glossy metal sphere that mirrors the light and the edges.

CRITICAL_LIGHT_SIDE = 0.05
CRITICAL_LIGHT_HEIGHT = 1.3
CRITICAL_LIGHT_CENTRE = (0.0, CRITICAL_LIGHT_HEIGHT, 0.1)
CRITICAL_FLOOR_ALBEDO = 0.5
# Irradiance straight below a small light: E = L A cos(theta) cos(theta') / d^2
# = L 0.05^2 / 1.3^2, so L = 1700 gives E = 2.5 and the floor's radiance
# 0.5 E / pi = 0.4 there; 1 m to the side E is still 1.0. The light hangs
# above the camera side of the objects, so their lit faces and their shadows
# are both in view, and out of the view itself.
CRITICAL_LIGHT_STRENGTH = 1700.0
CRITICAL_CAMERA = (0.0, 0.45, 1.6)
CRITICAL_TARGET = (0.0, 0.1, -0.2)
CRITICAL_YFOV = 0.7
CRITICAL_POLE_WIDTH = 0.005
CRITICAL_WIRE_WIDTH = 0.003
CRITICAL_SLAT_WIDTH = 0.010
CRITICAL_SLAT_GAP = 0.010
CRITICAL_SPHERE = ((0.3, 0.16, -0.15), 0.16)
CRITICAL_SPHERE_SEGMENTS = 64
CRITICAL_SPHERE_RINGS = 32


def critical_camera_rotation():
    """A pitch about +x that turns the camera's -z towards the target."""
    d = sub(CRITICAL_TARGET, CRITICAL_CAMERA)
    pitch = math.atan2(d[1], math.hypot(d[0], d[2]))
    return (math.sin(pitch / 2), 0.0, 0.0, math.cos(pitch / 2))


def build_critical():
    g = GltfBuilder("critical", "critical")
    grey = g.add_material(pbr_material("floor_grey", (CRITICAL_FLOOR_ALBEDO,) * 3))
    white = g.add_material(pbr_material("white", (0.8, 0.8, 0.8)))
    black = g.add_material(pbr_material("black", (0.03, 0.03, 0.03)))
    wood = g.add_material(pbr_material("fence", (0.7, 0.6, 0.45)))
    steel = g.add_material(pbr_material("wire_dark", (0.1, 0.1, 0.1)))
    metal = g.add_material(pbr_material("glossy_metal", (0.95, 0.93, 0.88), metallic=1.0,
                                        roughness=0.2))
    light = g.add_material(pbr_material("light", (0.8, 0.8, 0.8), emissive=(1.0, 1.0, 1.0),
                                        strength=CRITICAL_LIGHT_STRENGTH))

    floor = Mesh("floor", grey)
    floor.add_flat_quad([(-4.0, 0.0, 2.5), (4.0, 0.0, 2.5), (4.0, 0.0, -6.0), (-4.0, 0.0, -6.0)])
    g.add_mesh(floor)

    box = Mesh("box_white", white)
    box.add_box((-0.33, 0.11, -0.05), yaw_axes(math.radians(30)), (0.11, 0.11, 0.11))
    g.add_mesh(box)
    box = Mesh("box_black", black)
    box.add_box((-0.04, 0.11, 0.32), yaw_axes(math.radians(-20)), (0.06, 0.11, 0.06))
    g.add_mesh(box)

    sphere = Mesh("sphere_glossy", metal)
    sphere.add_uv_sphere(CRITICAL_SPHERE[0], CRITICAL_SPHERE[1], CRITICAL_SPHERE_SEGMENTS,
                         CRITICAL_SPHERE_RINGS)
    g.add_mesh(sphere)

    poles = Mesh("poles", steel)
    for x, z, h in [(-0.42, 0.15, 0.62), (0.42, 0.15, 0.62), (0.12, -0.45, 0.62)]:
        add_beam(poles, (x, 0.0, z), (x, h, z), CRITICAL_POLE_WIDTH)
    g.add_mesh(poles)

    wires = Mesh("wires", steel)
    for y in (0.25, 0.5):
        add_beam(wires, (-0.42, y, 0.15), (0.42, y, 0.15), CRITICAL_WIRE_WIDTH)
    add_beam(wires, (0.12, 0.6, -0.45), (-0.42, 0.4, 0.15), CRITICAL_WIRE_WIDTH)
    g.add_mesh(wires)

    fence = Mesh("fence", wood)
    z, thick = -0.75, 0.006
    x = -0.75
    while x + CRITICAL_SLAT_WIDTH <= 0.15 + 1e-9:
        fence.add_box((x + CRITICAL_SLAT_WIDTH / 2, 0.2, z), yaw_axes(0.0),
                      (CRITICAL_SLAT_WIDTH / 2, 0.2, thick / 2))
        x += CRITICAL_SLAT_WIDTH + CRITICAL_SLAT_GAP
    for y in (0.08, 0.34):
        fence.add_box((-0.3, y, z - thick / 2 - 0.005), yaw_axes(0.0), (0.45, 0.01, 0.005))
    g.add_mesh(fence)

    lamp = Mesh("light", light)
    cx, cy, cz = CRITICAL_LIGHT_CENTRE
    h = CRITICAL_LIGHT_SIDE / 2
    # counter-clockwise seen from below: the light faces -y
    lamp.add_flat_quad([(cx - h, cy, cz - h), (cx + h, cy, cz - h), (cx + h, cy, cz + h),
                        (cx - h, cy, cz + h)])
    g.add_mesh(lamp)

    g.add_camera("camera", CRITICAL_YFOV, CRITICAL_CAMERA, critical_camera_rotation())
    return g


# ---------------------------------------------------------------------------
# The glossy room: glossy and specular paths. A closed room of diffuse walls
# (albedo 0.6, the side walls tinted so that their reflections tell them
# apart) lit by one 30 cm square ceiling light the camera cannot see, holding
# metal spheres of roughness 0.05, 0.2 and 0.5, a glossy dielectric sphere
# (roughness 0.1) and a mirror-like metal block, so that much of the image is
# the light and the walls seen through glossy reflections. Metres, +y up, the
# floor at y = 0; the camera stands inside the room, in front of its front
# wall, and looks down -z.

GLOSSY_ROOM_LO = (-0.7, 0.0, -1.5)
GLOSSY_ROOM_HI = (0.7, 1.3, 0.5)
GLOSSY_WALL_ALBEDO = 0.6
GLOSSY_LIGHT_SIDE = 0.3
GLOSSY_LIGHT_CENTRE = (0.0, 1.2999, -0.75)
# Power 15 x 0.09 x pi = 4.2 W (R), 18 times the Cornell box light's, for a
# room of 21 times its area
GLOSSY_LIGHT_STRENGTH = 15.0
GLOSSY_CAMERA = (0.0, 0.62, 0.42)
GLOSSY_PITCH = math.radians(-12.0)
GLOSSY_YFOV = 0.85
GLOSSY_SPHERE_RADIUS = 0.17
GLOSSY_SPHERE_SEGMENTS = 40
GLOSSY_SPHERE_RINGS = 20
# (name, centre, base colour, metallic, roughness)
GLOSSY_SPHERES = [
    ("sphere_metal_r005", (-0.3, 0.17, -0.6), (0.95, 0.95, 0.95), 1.0, 0.05),
    ("sphere_metal_r02", (0.0, 0.17, -0.72), (0.95, 0.64, 0.54), 1.0, 0.2),
    ("sphere_metal_r05", (0.3, 0.17, -0.6), (0.91, 0.92, 0.92), 1.0, 0.5),
    ("sphere_dielectric_r01", (0.2, 0.17, -1.05), (0.1, 0.2, 0.6), 0.0, 0.1),
]
GLOSSY_BLOCK = ((-0.38, 0.3, -1.1), math.radians(25), (0.16, 0.3, 0.16))


def pitch_rotation(pitch):
    """The quaternion of a pitch about +x (negative: looking down)."""
    return (math.sin(pitch / 2), 0.0, 0.0, math.cos(pitch / 2))


def add_room(g, lo, hi, walls):
    """The six inward-facing walls of the box lo..hi, one mesh each:
    walls maps floor, ceiling, back_wall, front_wall, left_wall and right_wall
    (left: small x) to a material."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    faces = {
        "floor": [(x0, y0, z1), (x1, y0, z1), (x1, y0, z0), (x0, y0, z0)],
        "ceiling": [(x0, y1, z0), (x1, y1, z0), (x1, y1, z1), (x0, y1, z1)],
        "back_wall": [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0)],
        "front_wall": [(x1, y0, z1), (x0, y0, z1), (x0, y1, z1), (x1, y1, z1)],
        "left_wall": [(x0, y0, z1), (x0, y0, z0), (x0, y1, z0), (x0, y1, z1)],
        "right_wall": [(x1, y0, z0), (x1, y0, z1), (x1, y1, z1), (x1, y1, z0)],
    }
    for name in ("floor", "ceiling", "back_wall", "front_wall", "left_wall", "right_wall"):
        mesh = Mesh(name, walls[name])
        mesh.add_flat_quad(faces[name])
        g.add_mesh(mesh)


def add_ceiling_light(g, material, centre, side):
    """A square quad of the given side facing -y (counter-clockwise seen from below)."""
    lamp = Mesh("light", material)
    cx, cy, cz = centre
    h = side / 2
    lamp.add_flat_quad([(cx - h, cy, cz - h), (cx + h, cy, cz - h), (cx + h, cy, cz + h),
                        (cx - h, cy, cz + h)])
    g.add_mesh(lamp)


def build_glossy():
    g = GltfBuilder("glossy", "glossy")
    a = GLOSSY_WALL_ALBEDO
    white = g.add_material(pbr_material("wall_white", (a, a, a)))
    warm = g.add_material(pbr_material("wall_warm", (a, 0.3, 0.22)))
    cool = g.add_material(pbr_material("wall_cool", (0.22, 0.38, a)))
    add_room(g, GLOSSY_ROOM_LO, GLOSSY_ROOM_HI, {
        "floor": white, "ceiling": white, "back_wall": white, "front_wall": white,
        "left_wall": warm, "right_wall": cool})
    for name, centre, colour, metallic, roughness in GLOSSY_SPHERES:
        material = g.add_material(pbr_material(name, colour, metallic=metallic,
                                               roughness=roughness))
        sphere = Mesh(name, material)
        sphere.add_uv_sphere(centre, GLOSSY_SPHERE_RADIUS, GLOSSY_SPHERE_SEGMENTS,
                             GLOSSY_SPHERE_RINGS)
        g.add_mesh(sphere)
    mirror = g.add_material(pbr_material("block_metal_r005", (0.95, 0.95, 0.95),
                                         metallic=1.0, roughness=0.05))
    block = Mesh("block_metal_r005", mirror)
    centre, yaw, half = GLOSSY_BLOCK
    block.add_box(centre, yaw_axes(yaw), half)
    g.add_mesh(block)
    light = g.add_material(pbr_material("light", (0.8, 0.8, 0.8), emissive=(1.0, 1.0, 1.0),
                                        strength=GLOSSY_LIGHT_STRENGTH))
    add_ceiling_light(g, light, GLOSSY_LIGHT_CENTRE, GLOSSY_LIGHT_SIDE)
    g.add_camera("camera", GLOSSY_YFOV, GLOSSY_CAMERA, pitch_rotation(GLOSSY_PITCH))
    return g


# ---------------------------------------------------------------------------
# The small light: the Cornell box's geometry, walls and blocks with their
# published reflectances, lit only by a 1.5 cm square at the centre of the
# published light, 0.1 mm below the ceiling. Its radiance is 60 times the
# Cornell light's, so that the two emit nearly the same power
# (1020 x 0.015^2 = 0.23 against 17 x 0.130 x 0.105 = 0.23, red channel):
# the two scenes differ only in the light's size. Seen from the camera it
# covers about 6 x 1 pixels at 256 x 256; what it lights beyond the first
# bounce arrives through paths that rarely find it, and its shadows are sharp.

SMALL_LIGHT_SIDE = 0.015
SMALL_LIGHT_STRENGTH = 1020.0


def small_light_centre():
    """The centre of the published light, in glTF metres."""
    return centroid([cornell_to_gltf(p) for p in CORNELL_LIGHT])


def build_small_light():
    g = GltfBuilder("small-light", "small-light")
    white = g.add_material(pbr_material("white", (0.73, 0.73, 0.73)))
    red = g.add_material(pbr_material("red", (0.63, 0.065, 0.05)))
    green = g.add_material(pbr_material("green", (0.14, 0.45, 0.091)))
    light = g.add_material(pbr_material("light", (0.78, 0.78, 0.78),
                                        emissive=CORNELL_LIGHT_FACTOR,
                                        strength=SMALL_LIGHT_STRENGTH))

    def quads(name, material, faces):
        mesh = Mesh(name, material)
        for face in faces:
            mesh.add_flat_quad([cornell_to_gltf(p) for p in face])
        g.add_mesh(mesh)

    quads("floor", white, [CORNELL_FLOOR])
    quads("ceiling", white, [CORNELL_CEILING])
    quads("back_wall", white, [CORNELL_BACK_WALL])
    quads("left_wall_red", red, [CORNELL_LEFT_WALL])
    quads("right_wall_green", green, [CORNELL_RIGHT_WALL])
    quads("short_block", white, CORNELL_SHORT_BLOCK)
    quads("tall_block", white, CORNELL_TALL_BLOCK)
    add_ceiling_light(g, light, small_light_centre(), SMALL_LIGHT_SIDE)
    g.add_camera("camera", CORNELL_YFOV, cornell_to_gltf(CORNELL_CAMERA))
    return g


# ---------------------------------------------------------------------------
# The window: a dim room whose only light is a bright window in its back wall,
# seen straight on by the camera, so that HDR error, relative error and the
# displayed picture's error disagree. The window's radiance (12) saturates on
# screen and holds most of the HDR error of uniform sampling; the room (walls
# of albedo 0.35, two blocks) is lit by it alone and stays dim, where a viewer
# sees the noise. Metres, +y up, the floor at y = 0; the window is a quad
# facing +z, 1 mm in front of the back wall.

WINDOW_ROOM_LO = (-1.0, 0.0, -2.0)
WINDOW_ROOM_HI = (1.0, 1.6, 0.6)
WINDOW_WALL_ALBEDO = 0.35
WINDOW_LO = (-0.35, 0.55)  # x, y
WINDOW_HI = (0.35, 1.15)
WINDOW_Z = -1.999
WINDOW_STRENGTH = 12.0
WINDOW_COLOUR = (1.0, 0.93, 0.8)
WINDOW_CAMERA = (0.25, 0.75, 0.45)
WINDOW_YFOV = 1.0
# (centre, yaw, half sizes)
WINDOW_BLOCKS = [
    ((-0.45, 0.25, -1.3), math.radians(20), (0.2, 0.25, 0.2)),
    ((0.5, 0.4, -0.8), math.radians(-30), (0.15, 0.4, 0.15)),
]


def build_window():
    g = GltfBuilder("window", "window")
    a = WINDOW_WALL_ALBEDO
    grey = g.add_material(pbr_material("wall_grey", (a, a, a)))
    warm = g.add_material(pbr_material("wall_warm", (a, 0.22, 0.16)))
    add_room(g, WINDOW_ROOM_LO, WINDOW_ROOM_HI, {
        "floor": grey, "ceiling": grey, "back_wall": grey, "front_wall": grey,
        "left_wall": warm, "right_wall": grey})
    block_white = g.add_material(pbr_material("block_white", (0.7, 0.7, 0.7)))
    for i, (centre, yaw, half) in enumerate(WINDOW_BLOCKS):
        block = Mesh("block_%d" % i, block_white)
        block.add_box(centre, yaw_axes(yaw), half)
        g.add_mesh(block)
    light = g.add_material(pbr_material("window", (0.8, 0.8, 0.8), emissive=WINDOW_COLOUR,
                                        strength=WINDOW_STRENGTH))
    window = Mesh("light", light)
    (x0, y0), (x1, y1) = WINDOW_LO, WINDOW_HI
    window.add_flat_quad([(x0, y0, WINDOW_Z), (x1, y0, WINDOW_Z), (x1, y1, WINDOW_Z),
                          (x0, y1, WINDOW_Z)])
    g.add_mesh(window)
    g.add_camera("camera", WINDOW_YFOV, WINDOW_CAMERA)
    return g


# ---------------------------------------------------------------------------
# Checks of a written glTF file, independent of the builder above


def fail(where, what):
    raise SceneError("%s: %s" % (where, what))


def read_accessor(doc, blob, index):
    """The accessor's elements as tuples, after checking its bounds and alignment."""
    where = "accessor %d" % index
    if not 0 <= index < len(doc["accessors"]):
        fail(where, "does not exist")
    acc = doc["accessors"][index]
    ctype, atype, count = acc.get("componentType"), acc.get("type"), acc.get("count", 0)
    if ctype not in COMPONENT_SIZE or atype not in COMPONENT_COUNT or count < 1:
        fail(where, "bad componentType, type or count")
    vi = acc.get("bufferView")
    if vi is None or not 0 <= vi < len(doc["bufferViews"]):
        fail(where, "bufferView missing or out of range")
    view = doc["bufferViews"][vi]
    offset = acc.get("byteOffset", 0)
    size = COMPONENT_SIZE[ctype] * COMPONENT_COUNT[atype]
    if "byteStride" in view:
        fail("bufferView %d" % vi, "byteStride is not expected in these scenes")
    start = view.get("byteOffset", 0) + offset
    if offset % 4 or start % 4:
        fail(where, "byteOffset %d (view at %d) is not a multiple of 4" % (offset, start - offset))
    if offset + count * size > view["byteLength"]:
        fail(where, "%d elements of %d bytes overrun bufferView %d (%d bytes)"
             % (count, size, vi, view["byteLength"]))
    fmt = {5120: "b", 5121: "B", 5122: "h", 5123: "H", 5125: "I", 5126: "f"}[ctype]
    n = COMPONENT_COUNT[atype]
    flat = struct.unpack_from("<%d%s" % (count * n, fmt), blob, start)
    values = [tuple(flat[i * n:(i + 1) * n]) for i in range(count)]
    if ctype == FLOAT and not all(math.isfinite(c) for v in values for c in v):
        fail(where, "holds a value that is not finite")
    for key, pick in (("min", min), ("max", max)):
        if key in acc:
            if len(acc[key]) != n:
                fail(where, "%s has %d components, not %d" % (key, len(acc[key]), n))
            for k in range(n):
                actual = pick(v[k] for v in values)
                declared = f32(acc[key][k]) if ctype == FLOAT else acc[key][k]
                if declared != actual:
                    fail(where, "%s[%d] is %r, the data's is %r" % (key, k, acc[key][k], actual))
    return values


def validate_gltf(doc, blob, label):
    """Check the structure and the data of a document and its one binary buffer.

    Returns {mesh name: (positions, normals, triangles, material index)}."""
    if doc.get("asset", {}).get("version") != "2.0":
        fail(label, "asset.version is not 2.0")
    for ext in doc.get("extensionsRequired", []):
        fail(label, "requires extension %s" % ext)
    buffers = doc.get("buffers", [])
    if len(buffers) != 1 or buffers[0].get("byteLength") != len(blob):
        fail(label, "needs one buffer whose byteLength (%r) is the .bin size (%d)"
             % (buffers[0].get("byteLength") if buffers else None, len(blob)))
    for i, view in enumerate(doc["bufferViews"]):
        off = view.get("byteOffset", 0)
        if view.get("buffer") != 0 or off % 4 or off + view["byteLength"] > len(blob):
            fail("bufferView %d" % i, "buffer, byteOffset %d or byteLength %d out of range"
                 % (off, view["byteLength"]))
        if view.get("target") not in (None, ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER):
            fail("bufferView %d" % i, "unknown target %r" % view.get("target"))

    materials = doc.get("materials", [])
    uses_strength = False
    for i, m in enumerate(materials):
        pbr = m.get("pbrMetallicRoughness", {})
        factors = list(pbr.get("baseColorFactor", [1, 1, 1, 1]))
        factors += [pbr.get("metallicFactor", 1), pbr.get("roughnessFactor", 1)]
        factors += list(m.get("emissiveFactor", [0, 0, 0]))
        if not all(0.0 <= f <= 1.0 for f in factors):
            fail("material %d" % i, "a factor lies outside [0, 1]")
        ext = m.get("extensions", {}).get(EMISSIVE_STRENGTH)
        if ext is not None:
            uses_strength = True
            if not ext.get("emissiveStrength", 1.0) >= 0.0:
                fail("material %d" % i, "negative emissiveStrength")
    if uses_strength and EMISSIVE_STRENGTH not in doc.get("extensionsUsed", []):
        fail(label, "%s is used but not in extensionsUsed" % EMISSIVE_STRENGTH)

    meshes = {}
    for mi, mesh in enumerate(doc["meshes"]):
        for pi, prim in enumerate(mesh["primitives"]):
            where = "mesh %d '%s' primitive %d" % (mi, mesh.get("name", ""), pi)
            if prim.get("mode", TRIANGLES) != TRIANGLES:
                fail(where, "is not a triangle list")
            attrs = prim["attributes"]
            pacc = doc["accessors"][attrs["POSITION"]]
            if pacc["type"] != "VEC3" or pacc["componentType"] != FLOAT:
                fail(where, "POSITION is not a float VEC3")
            if "min" not in pacc or "max" not in pacc:
                fail(where, "POSITION accessor has no min/max (required by glTF 2.0)")
            positions = read_accessor(doc, blob, attrs["POSITION"])
            normals = read_accessor(doc, blob, attrs["NORMAL"])
            if len(normals) != len(positions):
                fail(where, "NORMAL count differs from POSITION count")
            for k, n in enumerate(normals):
                if abs(length(n) - 1.0) > 1e-6:
                    fail(where, "normal %d has length %.9f" % (k, length(n)))
            iacc = doc["accessors"][prim["indices"]]
            if iacc["componentType"] != UNSIGNED_SHORT or iacc["type"] != "SCALAR":
                fail(where, "indices are not u16 scalars")
            indices = [v[0] for v in read_accessor(doc, blob, prim["indices"])]
            if len(indices) % 3:
                fail(where, "%d indices is not a whole number of triangles" % len(indices))
            if max(indices) >= len(positions):
                fail(where, "index %d out of range (%d vertices)" % (max(indices), len(positions)))
            triangles = [tuple(indices[k:k + 3]) for k in range(0, len(indices), 3)]
            for k, (a, b, c) in enumerate(triangles):
                ng = cross(sub(positions[b], positions[a]), sub(positions[c], positions[a]))
                if length(ng) < 1e-12:
                    fail(where, "triangle %d is degenerate" % k)
                ng = normalize(ng)
                # winding and normals agree: counter-clockwise seen from the normal side
                if min(dot(ng, normals[v]) for v in (a, b, c)) <= 0.0:
                    fail(where, "triangle %d winds against its vertex normals" % k)
            material = prim.get("material")
            if material is not None and not 0 <= material < len(materials):
                fail(where, "material %d does not exist" % material)
            meshes[mesh.get("name", str(mi))] = (positions, normals, triangles, material)

    for i, cam in enumerate(doc.get("cameras", [])):
        p = cam.get("perspective", {})
        if cam.get("type") != "perspective" or not p.get("yfov", 0) > 0:
            fail("camera %d" % i, "not a perspective camera with yfov > 0")
        if not p.get("znear", 0) > 0 or not p.get("aspectRatio", 0) > 0:
            fail("camera %d" % i, "znear and aspectRatio must be > 0")
        if "zfar" in p and not p["zfar"] > p["znear"]:
            fail("camera %d" % i, "zfar must exceed znear")

    seen = set()
    scene = doc["scenes"][doc.get("scene", 0)]
    for ni in scene["nodes"]:
        if not 0 <= ni < len(doc["nodes"]) or ni in seen:
            fail(label, "scene node %d missing or repeated" % ni)
        seen.add(ni)
        node = doc["nodes"][ni]
        if "mesh" in node and not 0 <= node["mesh"] < len(doc["meshes"]):
            fail("node %d" % ni, "mesh out of range")
        if "camera" in node and not 0 <= node["camera"] < len(doc["cameras"]):
            fail("node %d" % ni, "camera out of range")
        if "matrix" in node or "scale" in node or "children" in node:
            fail("node %d" % ni, "only translation and rotation are expected")
        if "rotation" in node and abs(sum(c * c for c in node["rotation"]) - 1.0) > 1e-6:
            fail("node %d" % ni, "rotation is not a unit quaternion")
        if "mesh" in node and ("translation" in node or "rotation" in node):
            fail("node %d" % ni, "mesh nodes are expected to be in world space")
    if len(seen) != len(doc["nodes"]):
        fail(label, "a node is not in the scene")
    return meshes


def camera_of(doc, name):
    for node in doc["nodes"]:
        if node.get("name") == name and "camera" in node:
            return node, doc["cameras"][node["camera"]]["perspective"]
    fail(name, "no camera node")


def project(node, persp, p):
    """Normalised device coordinates (x, y) of world point p, and its depth."""
    q = node.get("rotation", [0.0, 0.0, 0.0, 1.0])
    inverse = (-q[0], -q[1], -q[2], q[3])
    c = quat_rotate(inverse, sub(p, node.get("translation", [0.0, 0.0, 0.0])))
    depth = -c[2]
    t = math.tan(persp["yfov"] / 2)
    return c[0] / (depth * t * persp["aspectRatio"]), c[1] / (depth * t), depth


def check_in_view(node, persp, points, what):
    for p in points:
        x, y, depth = project(node, persp, p)
        if depth <= persp["znear"] or abs(x) > 1.0 or abs(y) > 1.0:
            fail(what, "point %s projects to NDC (%.3f, %.3f) at depth %.3f, out of view"
                 % (tuple(round(c, 4) for c in p), x, y, depth))


def bounds_of(points):
    return ([min(p[k] for p in points) for k in range(3)],
            [max(p[k] for p in points) for k in range(3)])


def box_corners(lo, hi):
    return [(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]


def emitted_radiance(doc, material):
    m = doc["materials"][material]
    s = m.get("extensions", {}).get(EMISSIVE_STRENGTH, {}).get("emissiveStrength", 1.0)
    return [e * s for e in m.get("emissiveFactor", [0.0, 0.0, 0.0])]


def close(a, b, tol=1e-6):
    return all(abs(x - y) <= tol for x, y in zip(a, b))


def check_cornell_box(doc, meshes):
    label = "cornell-box.gltf"
    allp = [p for m in meshes.values() for p in m[0]]
    lo, hi = bounds_of(allp)
    # 556 x 548.8 x 559.2 mm, the published extent
    if not close(lo, [0.0, 0.0, -0.5592]) or not close(hi, [0.556, 0.5488, 0.0]):
        fail(label, "bounds %s..%s are not the published box" % (lo, hi))
    inside = centroid(box_corners(lo, hi))

    # walls face into the box, blocks face out of themselves
    for name in ("floor", "ceiling", "back_wall", "left_wall_red", "right_wall_green"):
        positions, normals, triangles, _ = meshes[name]
        for t in triangles:
            c = centroid([positions[v] for v in t])
            if dot(normals[t[0]], sub(inside, c)) <= 0.0:
                fail(label, "%s faces out of the box" % name)
    for name in ("short_block", "tall_block"):
        positions, normals, triangles, _ = meshes[name]
        middle = centroid(positions)
        for t in triangles:
            c = centroid([positions[v] for v in t])
            if dot(normals[t[0]], sub(c, middle)) <= 0.0:
                fail(label, "%s has a face pointing into the block" % name)
    # the red wall is on the camera's left (small x), the green on its right
    red_x = centroid(meshes["left_wall_red"][0])[0]
    green_x = centroid(meshes["right_wall_green"][0])[0]
    if not red_x < 0.01 < 0.55 < green_x:
        fail(label, "red wall at x = %.4f, green at %.4f: not red-left, green-right"
             % (red_x, green_x))

    positions, normals, triangles, material = meshes["light"]
    if len(triangles) != 2 or any(not close(n, (0.0, -1.0, 0.0)) for n in normals):
        fail(label, "the light is not one quad facing -y")
    llo, lhi = bounds_of(positions)
    if not close(llo, [0.213, f32(0.5487), -0.332]) or not close(lhi, [0.343, f32(0.5487), -0.227]):
        fail(label, "light bounds %s..%s" % (llo, lhi))
    if doc["materials"][material].get("doubleSided", False):
        fail(label, "the light must be single-sided")
    radiance = emitted_radiance(doc, material)
    if not close(radiance, (17.0, 12.0, 4.0), 1e-4):
        fail(label, "light radiance %s is not (17, 12, 4)" % radiance)

    node, persp = camera_of(doc, "camera")
    if not close(node["translation"], (0.278, 0.273, 0.8)) or "rotation" in node:
        fail(label, "camera node is not at (0.278, 0.273, 0.8) looking down -z")
    if abs(persp["yfov"] - 2 * math.atan(0.0125 / 0.035)) > 1e-9 or persp["aspectRatio"] != 1.0:
        fail(label, "camera yfov or aspectRatio")
    check_in_view(node, persp, box_corners(lo, hi), label + " box corner")

    # Direct irradiance at the floor's centre from the light, E = L A cos cos / d^2
    # summed over a 16 x 16 grid of the quad
    area = (lhi[0] - llo[0]) * (lhi[2] - llo[2])
    e = light_irradiance(llo, lhi, (0.278, 0.0, -0.2796), radiance[0])
    return {"light area m^2": round(area, 6), "floor-centre direct irradiance (R)": round(e, 4)}


def light_irradiance(llo, lhi, point, radiance, n=16):
    """Direct irradiance at an upward-facing point from a downward-facing
    horizontal quad llo..lhi of uniform radiance (midpoint rule)."""
    dx, dz = (lhi[0] - llo[0]) / n, (lhi[2] - llo[2]) / n
    e = 0.0
    for i in range(n):
        for j in range(n):
            q = (llo[0] + (i + 0.5) * dx, llo[1], llo[2] + (j + 0.5) * dz)
            d = sub(q, point)
            r2 = dot(d, d)
            cos_point = d[1] / math.sqrt(r2)
            e += radiance * dx * dz * cos_point * cos_point / r2
    return e


def check_critical(doc, meshes, sizes):
    label = "critical.gltf"
    if sum(sizes) >= 2 * 1024 * 1024:
        fail(label, "%d bytes, not under 2 MB" % sum(sizes))
    node, persp = camera_of(doc, "camera")
    if persp["aspectRatio"] != 1.0:
        fail(label, "camera aspectRatio is not 1")
    # the objects of interest are wholly in view; the floor reaches beyond it
    for name in ("box_white", "box_black", "sphere_glossy", "fence", "poles", "wires"):
        check_in_view(node, persp, meshes[name][0], "%s %s" % (label, name))
    # some of the view is background (rays miss): a ray through the top centre
    # of the image stays above the floor's plane
    _, y_far, _ = project(node, persp, (0.0, 0.0, -6.0))
    if not y_far < 0.9:
        fail(label, "the floor's far edge fills the top of the image")

    positions, normals, triangles, material = meshes["light"]
    llo, lhi = bounds_of(positions)
    if any(not close(n, (0.0, -1.0, 0.0)) for n in normals):
        fail(label, "the light does not face -y")
    if not close([lhi[0] - llo[0], lhi[2] - llo[2]], [0.05, 0.05], 1e-6):
        fail(label, "the light is not 5 cm square")
    if doc["materials"][material].get("doubleSided", False):
        fail(label, "the light must be single-sided")
    radiance = emitted_radiance(doc, material)[0]
    below = (centroid(positions)[0], 0.0, centroid(positions)[2])
    e = light_irradiance(llo, lhi, below, radiance)
    if not 1.0 <= e <= 3.0:
        fail(label, "irradiance below the light is %.3f, not within [1, 3]" % e)
    _, fhi = bounds_of(meshes["floor"][0])
    if fhi[1] != 0.0:
        fail(label, "the floor is not at y = 0")

    # the sphere: a few thousand triangles, smooth normals radial
    positions, normals, triangles, material = meshes["sphere_glossy"]
    centre, radius = CRITICAL_SPHERE
    if not 2000 <= len(triangles) <= 6000:
        fail(label, "sphere has %d triangles" % len(triangles))
    for p, n in zip(positions, normals):
        if abs(length(sub(p, centre)) - radius) > 1e-6 or not close(
                normalize(sub(p, centre)), n, 1e-6):
            fail(label, "sphere vertex %s is off the sphere or its normal not radial" % (p,))
    pbr = doc["materials"][material]["pbrMetallicRoughness"]
    if pbr["metallicFactor"] != 1.0 or pbr["roughnessFactor"] != 0.2:
        fail(label, "sphere material is not metallic 1, roughness 0.2")

    # thin things: width across the thinnest axis of each pole
    positions = meshes["poles"][0]
    lo, hi = bounds_of(positions[:24])
    if not close([hi[0] - lo[0], hi[2] - lo[2]], [0.005, 0.005], 1e-6):
        fail(label, "first pole is not 5 mm across")
    below_box = (-0.33, 0.0, 0.2)
    return {
        "light radiance": radiance,
        "irradiance below the light": round(e, 4),
        "floor radiance below the light (albedo 0.5)": round(CRITICAL_FLOOR_ALBEDO * e / math.pi, 4),
        "irradiance in front of box_white": round(light_irradiance(llo, lhi, below_box,
                                                                   radiance), 4),
        "sphere triangles": len(triangles),
        "triangles": sum(len(m[2]) for m in meshes.values()),
        "bytes": sum(sizes),
    }


def check_light_quad(doc, meshes, label, side):
    """The mesh 'light': one single-sided square quad of the given side facing
    -y. Returns its bounds and radiance."""
    positions, normals, triangles, material = meshes["light"]
    if len(triangles) != 2 or any(not close(n, (0.0, -1.0, 0.0)) for n in normals):
        fail(label, "the light is not one quad facing -y")
    llo, lhi = bounds_of(positions)
    if not close([lhi[0] - llo[0], lhi[2] - llo[2]], [side, side], 1e-6):
        fail(label, "the light is not %g m square" % side)
    if doc["materials"][material].get("doubleSided", False):
        fail(label, "the light must be single-sided")
    return llo, lhi, emitted_radiance(doc, material)


def check_faces_inward(meshes, names, inside, label):
    for name in names:
        positions, normals, triangles, _ = meshes[name]
        for t in triangles:
            c = centroid([positions[v] for v in t])
            if dot(normals[t[0]], sub(inside, c)) <= 0.0:
                fail(label, "%s faces out of the room" % name)


def check_small(label, sizes):
    if sum(sizes) >= 200 * 1024:
        fail(label, "%d bytes, not under 200 KB" % sum(sizes))


def check_glossy(doc, meshes, sizes):
    label = "glossy.gltf"
    check_small(label, sizes)
    lo, hi = bounds_of([p for m in meshes.values() for p in m[0]])
    if not close(lo, GLOSSY_ROOM_LO) or not close(hi, GLOSSY_ROOM_HI):
        fail(label, "bounds %s..%s are not the room" % (lo, hi))
    inside = centroid(box_corners(lo, hi))
    walls = ("floor", "ceiling", "back_wall", "front_wall", "left_wall", "right_wall")
    check_faces_inward(meshes, walls, inside, label)
    for name in walls:
        albedo = doc["materials"][meshes[name][3]]["pbrMetallicRoughness"]["baseColorFactor"]
        if max(albedo[:3]) != GLOSSY_WALL_ALBEDO:
            fail(label, "%s's albedo %s does not peak at %g" % (name, albedo[:3],
                                                               GLOSSY_WALL_ALBEDO))

    node, persp = camera_of(doc, "camera")
    if persp["aspectRatio"] != 1.0:
        fail(label, "camera aspectRatio is not 1")
    if not all(lo[k] < node["translation"][k] < hi[k] for k in range(3)):
        fail(label, "the camera is not inside the room")
    # the glossy objects wholly in view, with their metallic and roughness
    glossy = [(name, metallic, roughness) for name, _, _, metallic, roughness in GLOSSY_SPHERES]
    glossy.append(("block_metal_r005", 1.0, 0.05))
    for name, metallic, roughness in glossy:
        check_in_view(node, persp, meshes[name][0], "%s %s" % (label, name))
        pbr = doc["materials"][meshes[name][3]]["pbrMetallicRoughness"]
        if pbr["metallicFactor"] != metallic or pbr["roughnessFactor"] != roughness:
            fail(label, "%s is not metallic %g, roughness %g" % (name, metallic, roughness))
    for name, centre, _, _, _ in GLOSSY_SPHERES:
        for p, n in zip(meshes[name][0], meshes[name][1]):
            if abs(length(sub(p, centre)) - GLOSSY_SPHERE_RADIUS) > 1e-6 or not close(
                    normalize(sub(p, centre)), n, 1e-6):
                fail(label, "%s vertex %s is off the sphere or its normal not radial"
                     % (name, p))

    # the light: in the ceiling, out of the camera's view (seen only reflected)
    llo, lhi, radiance = check_light_quad(doc, meshes, label, GLOSSY_LIGHT_SIDE)
    if not hi[1] - 0.001 < llo[1] < hi[1]:
        fail(label, "the light is not just below the ceiling")
    for p in meshes["light"][0]:
        x, y, depth = project(node, persp, p)
        if depth > 0.0 and abs(x) <= 1.0 and abs(y) <= 1.0:
            fail(label, "the light's corner %s is in view" % (p,))
    area = (lhi[0] - llo[0]) * (lhi[2] - llo[2])
    below = (centroid(meshes["light"][0])[0], 0.0, centroid(meshes["light"][0])[2])
    return {
        "light power (R)": round(radiance[0] * area * math.pi, 4),
        "floor irradiance below the light": round(light_irradiance(llo, lhi, below,
                                                                   radiance[0]), 4),
        "triangles": sum(len(m[2]) for m in meshes.values()),
        "bytes": sum(sizes),
    }


def check_small_light(doc, meshes, sizes):
    label = "small-light.gltf"
    check_small(label, sizes)
    lo, hi = bounds_of([p for m in meshes.values() for p in m[0]])
    if not close(lo, [0.0, 0.0, -0.5592]) or not close(hi, [0.556, 0.5488, 0.0]):
        fail(label, "bounds %s..%s are not the Cornell box" % (lo, hi))
    inside = centroid(box_corners(lo, hi))
    check_faces_inward(meshes, ("floor", "ceiling", "back_wall", "left_wall_red",
                                "right_wall_green"), inside, label)

    node, persp = camera_of(doc, "camera")
    if not close(node["translation"], (0.278, 0.273, 0.8)) or "rotation" in node:
        fail(label, "camera node is not the Cornell box's")
    if persp["aspectRatio"] != 1.0:
        fail(label, "camera aspectRatio is not 1")
    check_in_view(node, persp, box_corners(lo, hi), label + " box corner")

    # the one emitter: 1.5 cm across at the centre of the Cornell light, with
    # the Cornell light's power to within 5 %
    llo, lhi, radiance = check_light_quad(doc, meshes, label, SMALL_LIGHT_SIDE)
    emitters = [m for m in range(len(doc["materials"])) if max(emitted_radiance(doc, m)) > 0]
    if len(emitters) != 1:
        fail(label, "%d emissive materials, not 1" % len(emitters))
    if not close(centroid(meshes["light"][0]), (0.278, f32(0.5487), -0.2795), 1e-6):
        fail(label, "the light is not at the centre of the Cornell light")
    area = (lhi[0] - llo[0]) * (lhi[2] - llo[2])
    cornell_power = 17.0 * 0.130 * 0.105
    power = radiance[0] * area
    if abs(power / cornell_power - 1.0) > 0.05:
        fail(label, "light power %.4f is not within 5 %% of the Cornell light's %.4f"
             % (power, cornell_power))
    e = light_irradiance(llo, lhi, (0.278, 0.0, -0.2796), radiance[0])
    return {"light radiance (R)": radiance[0], "power / Cornell light": round(
        power / cornell_power, 4), "floor-centre direct irradiance (R)": round(e, 4),
        "bytes": sum(sizes)}


def check_window(doc, meshes, sizes):
    label = "window.gltf"
    check_small(label, sizes)
    lo, hi = bounds_of([p for m in meshes.values() for p in m[0]])
    if not close(lo, WINDOW_ROOM_LO, 1e-6) or not close(hi, WINDOW_ROOM_HI, 1e-6):
        fail(label, "bounds %s..%s are not the room's" % (lo, hi))
    inside = centroid(box_corners(lo, hi))
    check_faces_inward(meshes, ("floor", "ceiling", "back_wall", "front_wall",
                                "left_wall", "right_wall"), inside, label)
    node, persp = camera_of(doc, "camera")
    if persp["aspectRatio"] != 1.0:
        fail(label, "camera aspectRatio is not 1")
    # the one emitter: the window, facing the camera, wholly in view
    positions, normals, triangles, material = meshes["light"]
    if len(triangles) != 2 or any(not close(n, (0.0, 0.0, 1.0)) for n in normals):
        fail(label, "the window is not one quad facing +z")
    if doc["materials"][material].get("doubleSided", False):
        fail(label, "the window must be single-sided")
    check_in_view(node, persp, positions, label + " window corner")
    emitters = [m for m in range(len(doc["materials"])) if max(emitted_radiance(doc, m)) > 0]
    if emitters != [material]:
        fail(label, "%d emissive materials, not the window alone" % len(emitters))
    radiance = emitted_radiance(doc, material)
    if not close(radiance, [WINDOW_STRENGTH * c for c in WINDOW_COLOUR], 1e-5):
        fail(label, "the window's radiance is %s" % (radiance,))
    llo, lhi = bounds_of(positions)
    return {"window radiance (R)": radiance[0],
            "window area": round((lhi[0] - llo[0]) * (lhi[1] - llo[1]), 4),
            "bytes": sum(sizes)}


# ---------------------------------------------------------------------------
# Writing and checking


def check_files(gltf_bytes, bin_bytes, label):
    doc = json.loads(gltf_bytes.decode("ascii"))
    return doc, validate_gltf(doc, bin_bytes, label)


SCENES = [
    ("cornell-box", build_cornell_box, lambda doc, meshes, sizes: check_cornell_box(doc, meshes)),
    ("critical", build_critical, check_critical),
    ("glossy", build_glossy, check_glossy),
    ("small-light", build_small_light, check_small_light),
    ("window", build_window, check_window),
]


def write_atomic(path, data):
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


def main(argv):
    parser = argparse.ArgumentParser(
        prog=PROG, usage="%(prog)s [--check] [--out DIR]",
        description=__doc__.split("\n\n", 2)[2], formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--check", action="store_true",
                        help="check the files on disk against a rebuild; write nothing")
    parser.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                      os.pardir),
                        help="folder that receives the scene folders (default: data/)")
    parser.add_argument("--quiet", action="store_true", help="print nothing but errors")
    parser.format_help = lambda: "Usage: " + __doc__.split("Usage: ", 1)[1]
    args = parser.parse_args(argv)

    for stem, build, check in SCENES:
        folder = os.path.normpath(os.path.join(args.out, stem))
        gltf_path = os.path.join(folder, stem + ".gltf")
        bin_path = os.path.join(folder, stem + ".bin")
        try:
            gltf_bytes, bin_bytes = build().files()
            doc, meshes = check_files(gltf_bytes, bin_bytes, stem + ".gltf")
            check(doc, meshes, (len(gltf_bytes), len(bin_bytes)))
            if args.check:
                for path, data in ((gltf_path, gltf_bytes), (bin_path, bin_bytes)):
                    with open(path, "rb") as f:
                        if f.read() != data:
                            fail(path, "differs from what this script writes; rerun it")
            else:
                os.makedirs(folder, exist_ok=True)
                write_atomic(bin_path, bin_bytes)
                write_atomic(gltf_path, gltf_bytes)
            # the files as they are on disk, read back
            with open(gltf_path, "rb") as f:
                disk_gltf = f.read()
            with open(bin_path, "rb") as f:
                disk_bin = f.read()
            doc, meshes = check_files(disk_gltf, disk_bin, gltf_path)
            figures = check(doc, meshes, (len(disk_gltf), len(disk_bin)))
        except (SceneError, OSError, ValueError, KeyError) as e:
            print("%s: %s" % (PROG, e), file=sys.stderr)
            return 1
        if not args.quiet:
            print("%s: ok: %s" % (gltf_path if not args.check else stem, ", ".join(
                "%s %s" % (k, v) for k, v in figures.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
