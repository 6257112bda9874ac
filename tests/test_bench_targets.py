"""`burnbake bench`'s targets table: each target reads its measure from the results, compares it
the right way round, and says "not measured" where the run did not measure it."""

from burnbake.tools.bench.targets import TARGETS, target_rows, targets_table


def _results(**over):
    r = {"kernels": [{"case": "sphere 1.00M mid-bake", "vertex_updates_per_s": 60e6}],
         "bake": {"vs_write": 2.0, "frame_s": 1.2, "frames": 240, "simulate_s": 0.96,
                  "steps": 480, "prepare_s": 0.8},
         "scene_bake": {"steps_per_s": 2600.0}, "warm": {"warm_s": 1.3},
         "help": {"help_s": 0.05}, "cold": None, "preview": {"exr_fps": 29.0}}
    r.update(over)
    return r


def test_each_target_is_met_missed_or_not_measured():
    rows = {t["key"]: t for t in target_rows(_results())}
    assert set(rows) == {t.key for t in TARGETS}
    assert rows["scene_bake_steps_per_s"]["met"] is True  # 2600 >= 2500
    assert rows["bake_vs_replay"]["met"] is False  # 2.0 > 1.5
    assert rows["frame_ms_100k"]["measure"] == 5.0 and rows["frame_ms_100k"]["met"]  # 1.2 s / 240
    assert rows["step_ms_100k"]["measure"] == 2.0 and rows["step_ms_100k"]["met"]
    assert rows["updates_per_s_1m"]["met"] is True
    assert rows["warm_1_frame_s"]["met"] is False and rows["help_s"]["met"] is True
    assert rows["first_compile_s"]["met"] is None  # the run did not measure it
    assert rows["prepare_100k_s"]["met"] is True and rows["preview_exr_fps"]["met"] is False
    table = "\n".join(targets_table(list(rows.values())))
    assert table.count("MISSED") == 3 and "not measured" in table


def test_a_quick_run_has_no_1m_sphere():
    quick = _results(kernels=[{"case": "sphere 100K mid-bake", "vertex_updates_per_s": 1e9}])
    rows = {t["key"]: t for t in target_rows(quick)}
    assert rows["updates_per_s_1m"]["met"] is None


def test_the_replay_floor_writes_exactly_the_bakes_own_samples(tmp_path):
    # the bench's floor for a bake is its own cache authored again: every attribute's samples
    # at the same times with the same values, and the static scene, in a layer that opens
    from pxr import Sdf, Usd

    from conftest import bake_ball
    from burnbake.tools.bench.bake import replay_samples

    cache = bake_ball(tmp_path, subdivisions=2, frames="1:6")
    seconds, read_seconds, saves = replay_samples(cache, tmp_path / "replay.usdc")
    assert seconds > 0 and read_seconds >= 0 and saves >= 1
    a = Sdf.Layer.FindOrOpen(str(cache))
    b = Sdf.Layer.FindOrOpen(str(tmp_path / "replay.usdc"))
    assert list(a.ListAllTimeSamples()) == list(b.ListAllTimeSamples()) == list(range(1, 7))
    compared = []

    def same(path):
        if path.IsPropertyPath():
            assert list(a.ListTimeSamplesForPath(path)) == list(b.ListTimeSamplesForPath(path))
            for t in a.ListTimeSamplesForPath(path):
                assert a.QueryTimeSample(path, t) == b.QueryTimeSample(path, t), (path, t)
                compared.append(path)

    a.Traverse(Sdf.Path.absoluteRootPath, same)
    assert any(str(p).endswith(".points") for p in compared)
    assert any("emission" in str(p) for p in compared)
    stage = Usd.Stage.Open(str(tmp_path / "replay.usdc"))
    original = Usd.Stage.Open(str(cache))
    assert [p.GetPath() for p in stage.Traverse()] == [p.GetPath() for p in original.Traverse()]
    assert stage.GetPrimAtPath("/Burn/Mesh").GetAttribute("faceVertexIndices").Get() == \
        original.GetPrimAtPath("/Burn/Mesh").GetAttribute("faceVertexIndices").Get()
