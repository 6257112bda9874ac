"""burnbake preview: the renderer against analytic cases, and whole previews of small bakes."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from burnbake.base import config
from burnbake.run.bake import bake
from burnbake.base.errors import InputError
from burnbake.preview import preview
from burnbake.preview.camera import (box_corners, key_light, look_camera, orbit_cameras,
                                     turn_angles)
from burnbake.preview.color import blackbody
from burnbake.preview.frames import MeshFrame, SpriteFrame, triangulate
from burnbake.preview.render import Ground, Renderer
from burnbake.preview.spec import OutputPattern, parse_frame_spec, parse_layers, parse_size

UP = np.array([0.0, 1.0, 0.0])
FAST = ["heat.spread_speed=1.0", "burn.burn_time=0.5", "refine.max_edge=null"]


def inside_triangle(px, py, tri):
    """Pixel centres (N,) inside the 2-D triangle tri (3, 2): the obvious NumPy reference."""
    (ax, ay), (bx, by), (cx, cy) = tri
    e0 = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
    e1 = (cx - bx) * (py - by) - (cy - by) * (px - bx)
    e2 = (ax - cx) * (py - cy) - (ay - cy) * (px - cx)
    return ((e0 >= 0) & (e1 >= 0) & (e2 >= 0)) | ((e0 <= 0) & (e1 <= 0) & (e2 <= 0))


def pixel_centres(w, h):
    y, x = np.mgrid[0:h, 0:w]
    return x + 0.5, y + 0.5


# --- the rasteriser ------------------------------------------------------------------------

def test_single_triangle_coverage_and_depth():
    # a triangle parallel to the image plane, 4 units in front of a perspective camera
    w, h = 96, 64
    cam = look_camera([0, 0, 4], [0, 0, 0], UP, width=w, height=h, fov=40.0)
    points = np.array([[-1.1, -0.7, 0.0], [1.3, -0.6, 0.0], [0.2, 0.9, 0.0]])
    depth, tri, bary = Renderer(w, h).rasterize(MeshFrame.from_arrays(points, [[0, 1, 2]]), cam)
    screen = cam.project(points)
    px, py = pixel_centres(w, h)
    expected = inside_triangle(px, py, screen[:, :2])
    covered = np.isfinite(depth)
    assert covered.sum() > 500
    np.testing.assert_array_equal(covered, expected)
    assert (tri[covered] == 0).all()
    # every covered pixel is at the plane's depth, 4 units along the view axis
    np.testing.assert_allclose(depth[covered], 4.0, rtol=1e-5)
    # the covered area is the triangle's projected area, to within its edge pixels
    (ax, ay), (bx, by), (cx, cy) = screen[:, :2]
    area = abs((bx - ax) * (cy - ay) - (by - ay) * (cx - ax)) / 2
    perimeter = sum(np.hypot(*(screen[i, :2] - screen[(i + 1) % 3, :2])) for i in range(3))
    assert abs(covered.sum() - area) < perimeter / 2


def test_shared_edges_are_watertight():
    # a fan of 12 triangles around a centre: every pixel of the disc is drawn exactly once
    w = h = 80
    cam = look_camera([0, 0, 5], [0, 0, 0], UP, width=w, height=h, half_height=1.2)
    ang = np.linspace(0, 2 * np.pi, 13)[:-1] + 0.1
    points = np.vstack([[0, 0, 0], np.stack([np.cos(ang), np.sin(ang), 0 * ang], 1)])
    faces = [[0, 1 + i, 1 + (i + 1) % 12] for i in range(12)]
    r = Renderer(w, h)
    depth, tri, _ = r.rasterize(MeshFrame.from_arrays(points, faces), cam)
    screen = cam.project(points)[:, :2]
    px, py = pixel_centres(w, h)
    hits = sum(inside_triangle(px, py, screen[f]).astype(int) for f in faces)
    assert np.isfinite(depth).sum() == (hits > 0).sum()
    # pixels the reference puts on two triangles' shared edge are still drawn, by one of them
    assert np.isfinite(depth)[hits > 1].all()


def test_perspective_correct_interpolation_on_a_tilted_quad():
    # a quad receding in depth; an attribute linear in world space (its x + 2·z) must come
    # out exactly as the world point seen through each pixel, not linearly across the screen
    w, h = 128, 96
    cam = look_camera([0, 1.0, 3.0], [0, 0, -1.0], UP, width=w, height=h, fov=50.0)
    points = np.array([[-1.5, 0, 1.0], [1.5, 0, 1.0], [1.5, 0, -4.0], [-1.5, 0, -4.0]])
    faces = [[0, 1, 2], [0, 2, 3]]
    attr = points[:, 0] + 2 * points[:, 2]
    depth, tri, bary = Renderer(w, h).rasterize(MeshFrame.from_arrays(points, faces), cam)
    covered = np.isfinite(depth)
    assert covered.sum() > 2000
    f = np.asarray(faces)[tri[covered]]
    b1, b2 = bary[covered, 0], bary[covered, 1]
    got = (1 - b1 - b2) * attr[f[:, 0]] + b1 * attr[f[:, 1]] + b2 * attr[f[:, 2]]
    # the world point of each pixel: its ray meets the plane y = 0
    px, py = pixel_centres(w, h)
    fx, fy, cx, cy = cam.intr.astype(np.float64)
    dirs = (((px - cx) / fx)[..., None] * cam.view[0, :3] - ((py - cy) / fy)[..., None]
            * cam.view[1, :3] + cam.view[2, :3])[covered]
    s = -cam.eye[1] / dirs[:, 1]
    world = cam.eye + s[:, None] * dirs
    np.testing.assert_allclose(got, world[:, 0] + 2 * world[:, 2], atol=2e-3)
    # depth is the camera-space z of that point
    np.testing.assert_allclose(depth[covered], s * (dirs @ cam.forward), rtol=1e-4)
    # screen-linear weights would be far off here: the test can tell the two apart
    screen = cam.project(points)
    sw = np.linalg.solve(np.c_[screen[[0, 1, 2], :2], np.ones(3)].T,
                         np.stack([px[covered], py[covered], np.ones(covered.sum())]))
    affine = sw.T @ attr[[0, 1, 2]]
    first = tri[covered] == 0
    assert np.abs(affine[first] - got[first]).max() > 0.2


def test_triangulate_fans_polygons():
    corners, face = triangulate(np.array([3, 4, 5]), np.arange(12))
    np.testing.assert_array_equal(face, [0, 1, 1, 2, 2, 2])
    np.testing.assert_array_equal(corners, [[0, 1, 2], [3, 4, 5], [3, 5, 6], [7, 8, 9],
                                            [7, 9, 10], [7, 10, 11]])


# --- light, ground, sprites ----------------------------------------------------------------

def cube(centre, half):
    m = trimesh.creation.box(extents=[2 * half] * 3)
    return m.vertices + np.asarray(centre), m.faces


def test_shadow_of_a_box_falls_where_the_light_says():
    # a cube floating over the ground, seen from straight above by an orthographic camera
    # (screen position is then linear in the ground plane)
    w = h = 160
    centre = np.array([0.0, 1.0, 0.0])
    v, f = cube(centre, 0.25)
    box = np.array([[-0.25, 0.0, -0.25], [0.25, 1.25, 0.25]])
    cam = look_camera([0, 5, 0], [0, 0, 0], [0, 0, -1], width=w, height=h, half_height=2.0)
    # the light turns with the camera: aim it from an ordinary view, then look down
    side = look_camera([3, 1.2, 3], [0, 0.5, 0], UP, width=w, height=h, fov=30)
    light = key_light(side, box, "Y")
    ground = Ground(0.0, np.zeros(3), 10.0, 100.0, np.array([1.0, 0, 0]), np.array([0, 0, 1.0]))
    mesh = MeshFrame.from_arrays(v, f)
    img = Renderer(w, h).render(mesh, SpriteFrame.from_arrays(), cam, light, ground, UP)
    depth = Renderer(w, h).rasterize(mesh, cam)[0]
    floor = ~np.isfinite(depth) & (img.rgba[..., 3] > 0.99)
    lum = img.rgba[..., :3].mean(axis=2)
    lit = np.median(lum[floor])
    shadow = floor & (lum < 0.5 * lit)
    assert shadow.sum() > 100
    # expected: the cube's centre carried along the light onto y = 0 (the shadow of a centrally
    # symmetric body under a parallel light is symmetric about that point)
    d = light.direction
    hit = centre - d * centre[1] / d[1]
    ex, ey, _ = cam.project(hit[None])[0]
    ys, xs = np.nonzero(shadow)
    assert math.hypot(xs.mean() + 0.5 - ex, ys.mean() + 0.5 - ey) < 1.5
    # and it is away from the cube itself (the light is not overhead)
    cx, cy, _ = cam.project(centre[None])[0]
    assert math.hypot(ex - cx, ey - cy) > 20


def test_a_lit_sphere_matches_lambert_and_the_sky_fill():
    # every visible pixel of a smooth sphere, silhouette included, against the analytic
    # shading of the sphere's true normal there (a convex body does not shadow its lit side)
    w = h = 96
    s = trimesh.creation.icosphere(4)
    cam = look_camera([0.5, 1.0, 4.0], [0, 0, 0], UP, width=w, height=h, half_height=1.1)
    light = key_light(cam, np.array([[-1.0] * 3, [1.0] * 3]), "Y")
    mesh = MeshFrame.from_arrays(s.vertices, s.faces, normals=s.vertex_normals)
    r = Renderer(w, h)
    img = r.render(mesh, SpriteFrame.from_arrays(), cam, light, None, UP)
    depth = r.rasterize(mesh, cam)[0]
    covered = np.isfinite(depth)
    px, py = pixel_centres(w, h)
    fx, fy, cx, cy = cam.intr.astype(np.float64)
    world = (cam.eye + ((px - cx) / fx)[..., None] * cam.view[0, :3]
             - ((py - cy) / fy)[..., None] * cam.view[1, :3]
             + depth[..., None] * cam.view[2, :3])[covered]
    n = world / np.linalg.norm(world, axis=1, keepdims=True)
    ndl = np.clip(n @ light.direction, 0, None)
    sky = 0.5 + 0.5 * n[:, 1]
    key, fill_up, fill_down = (np.asarray(c) for c in (config.PREVIEW_KEY, config.PREVIEW_SKY,
                                                       config.PREVIEW_BOUNCE))
    expected = 0.5 * (key * ndl[:, None] + fill_up * sky[:, None] + fill_down * (1 - sky[:, None]))
    lit = ndl > 0.05  # where the key's shadow-map edge is not in play
    np.testing.assert_allclose(img.rgba[covered][lit, :3], expected[lit], atol=0.03)


def flame(positions, temperature=1.0, **extra):
    n = len(positions)
    return {"positions": np.asarray(positions, np.float32),
            "temperature": np.full(n, temperature, np.float32), **extra}


def test_emissive_sprites_add_and_hdr_survives_in_the_exr(tmp_path, monkeypatch):
    import OpenImageIO as oiio

    from burnbake.preview.exr import write_exr

    monkeypatch.setattr(config, "PREVIEW_FIRE_INTENSITY", 6.0)
    w = h = 64
    cam = look_camera([0, 0, 5], [0, 0, 0], UP, width=w, height=h, half_height=1.0)
    light = key_light(cam, np.array([[-1.0] * 3, [1.0] * 3]), "Y")
    big = {"scales": np.full((1, 3), 1.2, np.float32)}
    r = Renderer(w, h)
    one = r.render(MeshFrame.empty(), SpriteFrame.from_arrays(fire=flame([[0, 0, 0]], **big)),
                   cam, light, None, UP)
    two = r.render(MeshFrame.empty(),
                   SpriteFrame.from_arrays(fire=flame([[0, 0, 0], [0, 0, 0.1]],
                                                      scales=np.full((2, 3), 1.2, np.float32))),
                   cam, light, None, UP)
    centre = one.rgba[h // 2, w // 2]
    # the flame's blackbody colour at its temperature, at nearly full weight at the centre
    expected = np.array(blackbody(config.PREVIEW_FIRE_KELVIN[1])) * 6.0
    np.testing.assert_allclose(centre[:3], expected, rtol=0.02)
    assert centre[:3].max() > 1.0 and centre[3] == 0.0  # HDR, and flames only add
    np.testing.assert_allclose(two.rgba[h // 2, w // 2, :3], 2 * centre[:3], rtol=1e-5)
    assert one.heat[h // 2, w // 2] == pytest.approx(
        0.2126 * centre[0] + 0.7152 * centre[1] + 0.0722 * centre[2], rel=1e-5)
    path = tmp_path / "f.exr"
    write_exr(path, one.rgba, one.z, one.heat)
    back = oiio.ImageInput.open(str(path)).read_image("float")
    np.testing.assert_allclose(back[h // 2, w // 2, :3], centre[:3], rtol=2e-3)  # half
    assert back[..., 0].max() > 1.0


def test_a_flame_is_stretched_along_its_velocity_and_shaped_by_its_orientation():
    w = h = 96
    cam = look_camera([0, 0, 5], [0, 0, 0], UP, width=w, height=h, half_height=1.0)
    light = key_light(cam, np.array([[-1.0] * 3, [1.0] * 3]), "Y")
    r = Renderer(w, h)

    def extent(**fire):
        img = r.render(MeshFrame.empty(), SpriteFrame.from_arrays(fire=flame([[0, 0, 0]], **fire)),
                       cam, light, None, UP)
        ys, xs = np.nonzero(img.rgba[..., 0] > 1e-4)
        return xs.max() - xs.min(), ys.max() - ys.min()

    round_x, round_y = extent(scales=np.full((1, 3), 0.3, np.float32))
    assert abs(round_x - round_y) <= 1
    fast_x, fast_y = extent(scales=np.full((1, 3), 0.3, np.float32),
                            velocities=np.array([[0, 8.0, 0]], np.float32))
    assert fast_y > 2 * fast_x and fast_x == pytest.approx(round_x, abs=1)
    # a flame 4x taller along its local z, turned 90 degrees about x: tall on screen
    q = np.array([[math.sin(math.pi / 4), 0, 0, math.cos(math.pi / 4)]], np.float32)
    tall_x, tall_y = extent(scales=np.array([[0.3, 0.3, 1.2]], np.float32), orientations=q)
    assert tall_y > 3 * tall_x


def test_smoke_composites_back_to_front():
    w = h = 48
    cam = look_camera([0, 0, 5], [0, 0, 0], UP, width=w, height=h, half_height=1.0)
    light = key_light(cam, np.array([[-1.0] * 3, [1.0] * 3]), "Y")
    red, blue = [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]
    r = Renderer(w, h)

    def render(order):
        pos = np.array([[0, 0, 0.5], [0, 0, -0.5]], np.float32)[order]  # z 0.5 is nearer
        colors = np.array([red, blue], np.float32)[order]
        smoke = {"positions": pos, "colors": colors, "opacity": np.ones(2, np.float32),
                 "scales": np.full((2, 3), 1.5, np.float32)}
        return r.render(MeshFrame.empty(), SpriteFrame.from_arrays(smoke=smoke), cam, light,
                        None, UP).rgba.copy()

    a, b = render([0, 1]), render([1, 0])
    np.testing.assert_array_equal(a, b)  # the order of the instances does not matter
    c = a[h // 2, w // 2]
    alpha = config.PREVIEW_SMOKE_DENSITY  # opacity 1 at the centre: density alone
    tint = np.asarray(config.PREVIEW_SKY) + config.PREVIEW_SMOKE_KEY * np.asarray(config.PREVIEW_KEY)
    # blue (far) laid first, red (near) over it
    np.testing.assert_allclose(c[0], tint[0] * alpha, rtol=0.02)
    np.testing.assert_allclose(c[2], tint[2] * alpha * (1 - alpha), rtol=0.02)
    np.testing.assert_allclose(c[3], alpha + alpha * (1 - alpha), rtol=0.02)


def test_sprites_behind_a_surface_are_hidden():
    w = h = 48
    cam = look_camera([0, 0, 5], [0, 0, 0], UP, width=w, height=h, half_height=1.0)
    light = key_light(cam, np.array([[-1.0] * 3, [1.0] * 3]), "Y")
    wall = MeshFrame.from_arrays([[-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0]],
                                 [[0, 1, 2], [0, 2, 3]])
    r = Renderer(w, h)
    plain = r.render(wall, SpriteFrame.from_arrays(), cam, light, None, UP).rgba.copy()
    behind = r.render(wall, SpriteFrame.from_arrays(fire=flame([[0, 0, -1.0]],
                      scales=np.full((1, 3), 0.5, np.float32))), cam, light, None, UP).rgba
    np.testing.assert_array_equal(behind, plain)
    front = r.render(wall, SpriteFrame.from_arrays(fire=flame([[0, 0, 1.0]],
                     scales=np.full((1, 3), 0.5, np.float32))), cam, light, None, UP).rgba
    assert front[h // 2, w // 2, 0] > plain[h // 2, w // 2, 0] + 0.5


# --- the auto camera -----------------------------------------------------------------------

def test_the_auto_camera_keeps_every_frame_in_view():
    rng = np.random.default_rng(3)
    boxes = []
    for k in range(20):  # a box that sags and a plume that rises and drifts
        lo = np.array([-0.5, 0.0, -0.4]) + rng.normal(0, 0.05, 3)
        hi = np.array([0.5, 1.0 - 0.02 * k, 0.4]) + np.array([0, 0.15 * k, 0.05 * k])
        boxes.append(np.stack([lo, hi]))
    union = np.stack([np.min([b[0] for b in boxes], 0), np.max([b[1] for b in boxes], 0)])
    frames = list(range(1, 41, 2))
    for up_axis, w, h in (("Y", 320, 240), ("Y", 200, 400), ("Z", 256, 256)):
        cams = orbit_cameras(union, turn_angles(frames, 1.5), width=w, height=h, elevation=25,
                             up_axis=up_axis)
        distances = {round(float(np.linalg.norm(c.eye - union.mean(0))), 9) for c in cams}
        assert len(distances) == 1  # the framing does not change as it turns
        for cam, box in zip(cams, boxes):
            p = cam.project(box_corners(box))
            assert (p[:, 2] > cam.near).all()
            assert (p[:, 0] >= 0).all() and (p[:, 0] <= w).all()
            assert (p[:, 1] >= 0).all() and (p[:, 1] <= h).all()
        # and it is not far away: some corner of the whole box nears the frame's edge
        p = np.concatenate([c.project(box_corners(union)) for c in cams])
        assert max(p[:, 0].max() / w, 1 - p[:, 0].min() / w, p[:, 1].max() / h,
                   1 - p[:, 1].min() / h) > 0.85


def test_turn_angles_loop():
    a = turn_angles([1, 5, 9, 13], 1.0)
    np.testing.assert_allclose(a, [0, np.pi / 2, np.pi, 3 * np.pi / 2])
    assert turn_angles([7], 2.0).tolist() == [0.0]


# --- names, frames, options ----------------------------------------------------------------

def test_frame_specs():
    have = list(range(1, 241))
    assert parse_frame_spec("1:240x4", have)[:3] == [1, 5, 9]
    assert parse_frame_spec("1:240x4", have)[-1] == 237
    assert parse_frame_spec("3", have) == [3]
    assert parse_frame_spec("1:3,10,2", have) == [1, 2, 3, 10]
    assert parse_frame_spec(None, have) == have
    for bad in ("1-5", "5:1", "1:5x0", "a", ""):
        with pytest.raises(InputError, match="--frames"):
            parse_frame_spec(bad, have)
    with pytest.raises(InputError, match="frame 241 is not in the cache"):
        parse_frame_spec("230:250", have)


def test_output_placeholders():
    p = OutputPattern("pv/turntable.####.exr", [1, 9])
    assert str(p.path(9)) == "pv/turntable.0009.exr" and p.format == "exr"
    assert str(OutputPattern("a.#.png", [1]).path(123)) == "a.123.png"
    assert str(OutputPattern("a.###.png", [1]).path(-4)) == "a.-004.png"
    assert str(OutputPattern("still.png", [7]).path(7)) == "still.png"
    with pytest.raises(InputError, match="need a '#' placeholder"):
        OutputPattern("still.exr", [1, 2])
    with pytest.raises(InputError, match="one run of '#'"):
        OutputPattern("a.##.b.##.exr", [1, 2])
    with pytest.raises(InputError, match="in the file name"):
        OutputPattern("f##/a.##.exr", [1, 2])
    with pytest.raises(InputError, match=".exr or .png"):
        OutputPattern("a.##.tif", [1, 2])
    with pytest.raises(InputError, match="--format"):
        OutputPattern("a.##.exr", [1, 2], "png")


def test_size_and_layers():
    assert parse_size("640x360") == (640, 360) and parse_size((32, 16)) == (32, 16)
    for bad in ("640", "8x8", "0x100", "axb"):
        with pytest.raises(InputError, match="--size"):
            parse_size(bad)
    assert parse_layers("smoke, mesh") == ("smoke", "mesh")
    for bad in ("", "mesh,fog"):
        with pytest.raises(InputError, match="--layers"):
            parse_layers(bad)


# --- whole previews of small bakes ---------------------------------------------------------

@pytest.fixture(scope="module")
def mesh_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("mesh") / "sphere.ply"
    trimesh.creation.icosphere(2).export(path)
    return path


@pytest.fixture(scope="module")
def cache(mesh_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("bake") / "sphere.usdc"
    bake(mesh_path, output=out, frames="1:12", overrides=FAST)
    return out


def read_exr(path):
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    spec = inp.spec()
    pixels = inp.read_image("float")
    inp.close()
    return spec, pixels


def test_exr_channels_types_and_compression(cache, tmp_path):
    import OpenImageIO as oiio

    report = preview(cache, output=tmp_path / "t.####.exr", frames="1:12x11", size=(64, 48))
    assert [p.split("/")[-1] for p in report.files] == ["t.0001.exr", "t.0012.exr"]
    spec, pixels = read_exr(tmp_path / "t.0012.exr")
    assert (spec.width, spec.height) == (64, 48)
    assert tuple(spec.channelnames) == ("R", "G", "B", "A", "Z", "heat")
    assert [str(t) for t in spec.channelformats] == ["half"] * 4 + ["float", "half"]
    assert spec.getattribute("compression") == "zip"
    assert spec.alpha_channel == 3 and spec.z_channel == 4
    assert spec.format == oiio.TypeHalf or str(spec.format) in ("half", "float")
    # the sphere is in the middle: opaque, at a finite depth; burning surface glows
    assert pixels[24, 32, 3] == 1.0 and np.isfinite(pixels[24, 32, 4])
    assert not list(tmp_path.glob(".*tmp*"))


def test_the_same_cache_gives_identical_images(cache, tmp_path):
    import numba

    a = preview(cache, output=tmp_path / "a.##.exr", frames="6:8", size=(80, 60))
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        b = preview(cache, output=tmp_path / "b.##.exr", frames="6:8", size=(80, 60))
    finally:
        numba.set_num_threads(threads)
    for fa, fb in zip(a.files, b.files):
        np.testing.assert_array_equal(read_exr(fa)[1], read_exr(fb)[1])


def test_png_frames_and_contact_sheet(cache, tmp_path):
    from PIL import Image

    report = preview(cache, output=tmp_path / "p.###.png", frames="1:12x2", size=(64, 64),
                     contact_sheet=tmp_path / "sheet.png", layers="mesh", ground=False)
    assert len(report.files) == 6 and report.format == "png"
    im = Image.open(report.files[0])
    assert im.mode == "RGB" and im.size == (64, 64)
    sheet = Image.open(tmp_path / "sheet.png")
    assert sheet.size[0] > 2 * 64 and sheet.size[1] > 64  # a grid of the 6 frames
    assert report.frames_per_second > 0 and report.ms_per_frame > 0


@pytest.mark.parametrize("overrides", [
    ["particles.fire.count=0", "particles.smoke.count=0"],
    ["structure.topology=varying", "structure.blocks=[2,2,2]"],
], ids=["no-particles", "varying-topology"])
def test_other_caches_preview(mesh_path, tmp_path, overrides):
    out = tmp_path / "c.usdc"
    bake(mesh_path, output=out, frames="1:24", overrides=FAST + overrides)
    report = preview(out, output=tmp_path / "v.####.exr", frames="1:24x23", size=(48, 48))
    assert len(report.files) == 2
    for f in report.files:
        _, px = read_exr(f)
        assert px[24, 24, 3] == 1.0  # the mesh is drawn in the middle


def test_points_only_caches_draw_their_particles(mesh_path, tmp_path):
    # particles.schema: points leaves no instancers: the preview reads the Points prims, and
    # draws the same live flames the instancers of a `both` cache hold
    from burnbake.outputs.usd import CacheReader

    frames = {}
    for schema in ("points", "both"):
        out = tmp_path / f"{schema}.usdc"
        bake(mesh_path, output=out, frames="1:24", overrides=FAST + [f"particles.schema={schema}"])
        reader = CacheReader(out)
        assert reader.pools == ["Fire", "Smoke"]
        frames[schema] = {name: reader.pool_frame(name, 24) for name in reader.pools}
        report = preview(out, output=tmp_path / f"{schema}.####.exr", frames="24",
                         size=(48, 48), layers="fire", ground=False)
        _, px = read_exr(report.files[0])
        assert px[..., 5].max() > 1.0  # flames glow, HDR
    both, points = frames["both"]["Fire"], frames["points"]["Fire"]
    live = ~np.isin(both["ids"], both["invisible_ids"])
    assert live.sum() == len(points["positions"]) > 0
    np.testing.assert_allclose(np.sort(points["positions"], axis=0),
                               np.sort(both["positions"][live], axis=0), atol=1e-6)


def test_emission_primvar_is_used_when_present(cache, tmp_path):
    # the look issue adds burn:emission (colour3f per vertex, HDR linear): used as is
    import shutil

    from pxr import Sdf, Usd, UsdGeom, Vt

    path = tmp_path / "em.usdc"
    shutil.copy(cache, path)
    stage = Usd.Stage.Open(str(path))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Burn/Mesh"))
    n = len(mesh.GetPointsAttr().Get(1))
    pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("burn:emission", Sdf.ValueTypeNames.Color3fArray,
                                                 UsdGeom.Tokens.vertex)
    pv.GetAttr().Clear()  # the bake's own samples (caches have burn:emission now)
    pv.Set(Vt.Vec3fArray.FromNumpy(np.tile(np.float32([10.0, 0, 0]), (n, 1))))
    stage.Save()
    report = preview(path, output=tmp_path / "e.exr", frames="1", size=(48, 48),
                     layers="mesh")
    _, px = read_exr(report.files[0])
    assert px[24, 24, 5] == pytest.approx(2.126, rel=1e-3)  # heat = luminance(10, 0, 0)
    assert px[24, 24, 0] > 10.0


def _mesh_rows(path):
    """Rows of an EXR (rendered without the ground) where the mesh is: finite depth."""
    _, pixels = read_exr(path)
    rows = np.flatnonzero(np.isfinite(pixels[:, :, 4]).any(axis=1))
    return rows, pixels.shape[0]


def test_the_default_framing_holds_the_object_and_all_frames_the_smoke(mesh_path, tmp_path):
    # smoke that rises fast, far above the sphere, by the last frame
    out = tmp_path / "smoke.usdc"
    bake(mesh_path, output=out, frames="1:60", overrides=FAST + [
        "particles.smoke.buoyancy=3.0", "particles.smoke.smolder_rate=3000",
        "particles.smoke.lifetime=3.0"])
    h = {}
    for framing in ("object", "all"):
        report = preview(out, output=tmp_path / f"{framing}.##.exr", frames="1,30,60",
                         size=(64, 64), ground=False, framing=framing)
        assert report.framing == framing
        h[framing] = {}
        for f in (1, 30, 60):
            rows, height = _mesh_rows(tmp_path / f"{framing}.{f:02d}.exr")
            assert len(rows) or f > 1  # (late, the burnt-out sphere may be gone)
            assert not len(rows) or (rows[0] > 0 and rows[-1] < height - 1)  # never cut off
            h[framing][f] = len(rows) / height
    assert h["object"][1] >= 0.4  # the object fills the frame
    # framing everything backs the camera off to take in the smoke: the object is smaller
    assert h["all"][1] < 0.8 * h["object"][1]
    assert preview(out, output=tmp_path / "d.##.exr", frames="1", size=(32, 32),
                   ground=False).framing == "object"


def test_a_camera_prim_of_the_cache(cache, tmp_path):
    import shutil

    from pxr import Gf, Usd, UsdGeom

    path = tmp_path / "cam.usdc"
    shutil.copy(cache, path)
    stage = Usd.Stage.Open(str(path))
    cam = UsdGeom.Camera.Define(stage, "/Burn/Cam")
    # off to the side, looking at the sphere (the origin) from +X
    cam.AddTransformOp().Set(Gf.Matrix4d().SetLookAt(Gf.Vec3d(6, 0, 0), Gf.Vec3d(0, 0, 0),
                                                     Gf.Vec3d(0, 1, 0)).GetInverse())
    cam.CreateFocalLengthAttr(50.0)
    cam.CreateHorizontalApertureAttr(20.955)
    stage.Save()
    report = preview(path, output=tmp_path / "c.exr", frames="12", size=(64, 64),
                     camera="/Burn/Cam", ground=False, layers="mesh")
    _, px = read_exr(report.files[0])
    assert px[32, 32, 3] == 1.0 and px[0, 0, 3] == 0.0
    # the sphere (radius 1) is 6 units away: its near side at depth 5
    assert px[32, 32, 4] == pytest.approx(5.0, abs=0.1)
    # its silhouette spans 2·tan(asin(1/6))·focal/aperture of the image width (~31 pixels)
    across = (px[32, :, 3] > 0.5).sum()
    expected = 64 * math.tan(math.asin(1 / 6)) / (20.955 / 100)
    assert abs(across - expected) <= 2


def test_a_z_up_cache_stands_on_its_ground(mesh_path, tmp_path):
    out = tmp_path / "z.usdc"
    bake(mesh_path, output=out, frames="1:2", overrides=FAST, up_axis="Z")
    report = preview(out, output=tmp_path / "z.##.exr", frames="1:2", size=(64, 64),
                     layers="mesh", elevation=30)
    for f in report.files:
        _, px = read_exr(f)
        assert (px[0, :, 3] == 0).all()  # sky above
        assert (px[-1, :, 3] > 0.9).all()  # ground below
        assert px[32, 32, 3] == 1.0


def test_bad_inputs_are_one_line_and_exit_2(cache, tmp_path):
    from click.testing import CliRunner

    from burnbake.cli.main import cli

    def call(*args):
        r = CliRunner().invoke(cli, ["preview", *map(str, args)])
        return r.exit_code, r.stderr.strip().splitlines()

    notusd = tmp_path / "n.usdc"
    notusd.write_text("hello")
    cases = [(tmp_path / "none.usdc", "-o", tmp_path / "x.exr"),
             (notusd, "-o", tmp_path / "x.exr"),
             (cache, "-o", tmp_path / "x.exr"),  # 12 frames, no placeholder
             (cache, "-o", tmp_path / "x.##.exr", "--frames", "1:99"),
             (cache, "-o", tmp_path / "x.##.exr", "--camera", "/Burn/NoCam"),
             (cache, "-o", tmp_path / "x.##.exr", "--size", "5x5"),
             (cache, "-o", tmp_path / "x.##.jpg"),
             (cache, "-o", tmp_path / "x.##.exr", "--layers", "fog"),
             (cache, "-o", tmp_path / "x.##.exr", "--framing", "tight")]
    for args in cases:
        code, err = call(*args)
        assert code == 2 and len(err) == 1 and err[0].startswith("burnbake: "), (args, err)
    assert not list(tmp_path.glob("x*")) and not list(tmp_path.glob(".*tmp*"))


def test_cli_json_report(cache, tmp_path):
    run = subprocess.run(
        [sys.executable, "-m", "burnbake.cli.main", "preview", str(cache), "-o",
         str(tmp_path / "pv" / "f.####.png"), "--frames", "1:12x4", "--size", "64x64",
         "--json", "--quiet", "--contact-sheet", str(tmp_path / "s.png")],
        capture_output=True, text=True, cwd=tmp_path)  # not the checkout: see test_python_dash_m
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""
    report = json.loads(run.stdout)
    assert report["frames"] == [1, 5, 9] and len(report["files"]) == 3
    assert (tmp_path / "pv" / "f.0009.png").exists() and (tmp_path / "s.png").exists()
