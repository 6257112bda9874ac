"""format_table: the bench's results as the plain-text tables the README quotes."""

from __future__ import annotations

import importlib

from burnbake.tools.bench.export import format_export
from burnbake.tools.bench.targets import target_rows, targets_table


def _start_lines(r: dict) -> list[str]:
    lines = [""]
    if r.get("help"):
        lines.append(f"burnbake --help: {r['help']['help_s']:.3f} s wall")
    w = r.get("warm")
    if w:
        lines.append(f"{w['case']}: {w['warm_s']:.2f} s wall (first run {w['first_s']:.2f} s)")
    c = r.get("cold")
    if c:
        lines.append(f"{c['case']}: {c['wall_s']:.1f} s wall, {c['compile_s']:.1f} s of it "
                     f"compiling; burnbake warmup into an empty cache {c['warmup_s']:.1f} s")
    return lines


def _scene_bake_table(sb: dict | None) -> list[str]:
    if not sb:
        return []
    lines = ["", f"the paper's scene in a real bake ({sb['case']}; steps/s = steps / seconds "
             f"inside the simulation's calls; load average {sb['load']:.1f})",
             f"{'threads':>7}{'writer':>13}{'steps/s':>10}{'simulate s':>12}{'frames s':>10}"
             f"{'bake s':>8}{'2nd run':>9}"]
    for x in sb["rows"]:
        # the default row: "2>1" where a small mesh's default left the writer a core
        kernels = x.get("kernel_threads", x["threads"])
        label = f"{x['threads']}" if kernels == x["threads"] else f"{x['threads']}>{kernels}"
        lines.append(f"{label:>7}{'writing' if x['writing'] else 'dropped':>13}"
                     f"{x['steps_per_s']:>10,.0f}{x['simulate_s']:>12.2f}{x['frame_s']:>10.2f}"
                     f"{x['bake_s']:>8.2f}{x['spread']:>9.0%}")
    return lines


def _threads_table(t: dict | None) -> list[str]:
    if not t:
        return []
    by = {(row["threads"], row["busy"]): row for row in t["rows"]}
    lines = ["", f"threads ({t['layer']} layer, OMP_WAIT_POLICY {t['wait_policy']}): the "
             f"paper's scene, {t['scene']}, steps/s; a bake of a {t['bake']}, seconds",
             f"{'threads':>7}{'scene alone':>13}{'scene busy':>12}{'bake s alone':>14}"
             f"{'bake s busy':>13}"]
    for k in sorted({k for k, _ in by}):
        a, b = by.get((k, False)), by.get((k, True))
        lines.append(f"{k:>7}{a['scene_steps_per_s']:>13,.0f}{b['scene_steps_per_s']:>12,.0f}"
                     f"{a['bake_s']:>14.2f}{b['bake_s']:>13.2f}")
    return lines


def format_table(r: dict) -> str:
    """The results as plain-text tables (what the closing notes quote)."""
    lines = [f"burnbake bench ({'quick' if r['quick'] else 'full'}; "
             f"{r['machine']['numba_threads']} numba threads)", ""]
    if r["kernels"]:
        lines.append(f"{'case':<24}{'burning':>8}{'vertices':>10}{'step ms':>10}{'steps/s':>10}"
                     f"{'Mupd/s':>9}{'numpy ms':>10}{'x numpy':>9}{'floor ms':>10}{'x floor':>9}")
    for k in r["kernels"]:
        lines.append(
            f"{k['case']:<24}{k['burning']:>8.0%}{k['vertices']:>10,}{k['step_ms']:>10.3f}{k['steps_per_s']:>10,.0f}"
            f"{k['vertex_updates_per_s'] / 1e6:>9.1f}{k['numpy_step_ms']:>10.1f}"
            f"{k['vs_numpy']:>9.0f}{k['floor_ms']:>10.3f}{k['vs_floor']:>9.2f}")
    if r.get("blocks"):
        lines += ["", f"{'blocks (MODEL 5-6)':<24}{'blocks':>7}{'out verts':>11}{'step ms off':>13}"
                  f"{'on':>8}{'steps/s off':>13}{'on':>8}{'frame ms off':>14}{'on':>8}"]
        for k in r["blocks"]:
            lines.append(
                f"{k['case']:<24}{k['blocks']:>7,}{k['output_vertices']:>11,}{k['step_ms_off']:>13.3f}"
                f"{k['step_ms_on']:>8.3f}{1e3 / k['step_ms_off']:>13,.0f}{1e3 / k['step_ms_on']:>8,.0f}"
                f"{k['frame_ms_off']:>14.2f}{k['frame_ms_on']:>8.2f}")
    sc = r.get("scene")
    if sc:
        total = sc["stages_ms"]
        lines += ["", f"the paper's scene: {sc['case']}, {sc['triangles']:,} triangles, "
                  f"{sc['fire_count']} fire + {sc['smoke_count']} smoke particles "
                  f"({sc['fire_live']} + {sc['smoke_live']} alive), {sc['burning']:.0%} burning, "
                  f"{sc['steps_in']} steps in; each stage timed on its own",
                  f"{'stage':<28}{'ms/step':>9}{'share':>8}"]
        for key, label in (("vertices", "vertices (heat, burn, §4)"), ("blocks", "blocks (§5-6)"),
                           ("particles", "particles (§8)")):
            ms = sc[f"{key}_ms"]
            lines.append(f"{label:<28}{ms:>9.3f}{ms / total:>8.0%}")
        lines += [f"{'the stages, one by one':<28}{total:>9.3f}",
                  f"{'whole step (fused, timed)':<28}{sc['step_ms']:>9.3f}{'':>8}  = "
                  f"{sc['steps_per_s']:,.0f} steps/s",
                  f"{'frame outputs (per frame)':<28}{sc['frame_ms']:>9.3f}",
                  "the look's share (issue 9): per step, of the whole step",
                  f"{'  inside test (§8)':<28}{sc['inside_ms']:>9.3f}"
                  f"{sc['inside_ms'] / sc['step_ms']:>8.0%}  every live slot; a step skips "
                  f"{sc.get('inside_skipped', 0.0):.0%} (clearance)",
                  f"{'  emitting-area pass':<28}{sc['weights_ms']:>9.3f}"
                  f"{sc['weights_ms'] / sc['step_ms']:>8.0%}",
                  "  per frame, of the frame outputs",
                  f"{'  albedo, glow (welded)':<28}{sc['look_frame_ms']:>9.3f}"
                  f"{sc['look_frame_ms'] / sc['frame_ms']:>8.0%}",
                  f"{'  creased normals':<28}{sc['normals_frame_ms']:>9.3f}"
                  f"{sc['normals_frame_ms'] / sc['frame_ms']:>8.0%}",
                  f"{'  flame shapes, glow':<28}{sc['flames_frame_ms']:>9.3f}"
                  f"{sc['flames_frame_ms'] / sc['frame_ms']:>8.0%}"]
    su = r.get("support")
    if su:
        lines += ["", f"support (MODEL 5.6): {su['case']} {su['frames_in']} frames into a wood "
                  f"bake, {su['pieces']} pieces ({su['moving']} moving), {su['broken']} links "
                  f"broken, {su['removed']} of {su['blocks']} blocks removed: a whole step "
                  f"{su['step_ms_on']:.3f} ms with support, {su['step_ms_off']:.3f} ms without "
                  f"({su['overhead']:+.0%})"]
    if r.get("cuda"):
        from burnbake.tools.bench.cuda import format_cuda_table

        lines += format_cuda_table(r)
    b = r.get("bake")
    if not b:  # --device cuda: the CPU cases were not run
        return "\n".join(lines)
    lines += ["", f"{'case':<22}{'bake s':>8}{'simulate s':>12}{'frames s':>10}{'replay s':>10}"
              f"{'x replay':>10}{'cache MB':>10}",
              f"{b['case']:<22}{b['bake_s']:>8.2f}{b['simulate_s']:>12.2f}{b['frame_s']:>10.2f}"
              f"{b['write_only_s']:>10.2f}{b['vs_write']:>10.2f}{b['cache_mb']:>10.1f}"]
    if "replay_saves" in b:  # replay: the bake's own samples written again (bench/bake.py)
        lines.append(f"  replay: every sample of the bake's cache authored again through Sdf, "
                     f"{b['replay_saves']} saves (reading them back, {b['replay_read_s']:.2f} s, "
                     f"left out); arrays of its shapes through CacheWriter: "
                     f"{b['arrays_write_s']:.2f} s (x {b['vs_arrays_write']:.2f})")
    lines += _start_lines(r)
    pv = r.get("preview")
    if pv:
        lines += ["", f"preview {pv['case']} (a wood bake, 3000 + 1800 particles, "
                  f"{pv['sprites']:,} alive; {pv['triangles']:,} triangles; load average "
                  f"{pv['load']:.1f})",
                  f"{'stage':<32}{'wall ms':>9}{'cpu ms':>9}",
                  f"{'read the frame through pxr':<32}{pv['read_ms']:>9.1f}{pv['read_cpu_ms']:>9.1f}",
                  f"{'render (all kernels)':<32}{pv['render_ms']:>9.1f}{pv['render_cpu_ms']:>9.1f}",
                  f"{'EXR encode + write (OpenEXR)':<32}{pv['encode_ms']:>9.1f}{pv['encode_cpu_ms']:>9.1f}",
                  f"read + render alone: {pv['read_render_fps']:.1f} fps; whole previews of "
                  f"{pv['frames']} frames (encoding on the writer thread): {pv['exr_fps']:.1f} fps "
                  f"to EXR, {pv['png_fps']:.1f} fps to PNG"]
    lines += format_export(r.get("export"))
    lines += _scene_bake_table(r.get("scene_bake"))
    for name, result in (r.get("extra") or {}).items():
        lines += importlib.import_module(name).format_lines(result)
    lines += targets_table(r.get("targets") or target_rows(r))
    load = r.get("load")
    if load:
        lines += [f"load average at the end: {load[0]:.1f} (1 min), {load[1]:.1f} (5 min) on "
                  f"{r['machine']['cpus']} CPUs"]
    return "\n".join(lines)
