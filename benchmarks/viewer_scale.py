"""How large, and how fast in headless Chromium, the page of `relscene show --html --plan` is for containers of n cartons.

Usage (docs/viewer.md has the table it made):

    python benchmarks/viewer_scale.py [--sizes 100 500 2000] [--loads 2] [--steps 24] [--keep DIR]
    python benchmarks/viewer_scale.py --page PAGE.html      # one page already written

For each n: `relscene generate --kind container --blocks n --seed 0`, then
`relscene show --html --plan --jobs 1` (timed: analysis, plan and page), then
in Chromium (1200 x 800, WebGL in software: SwiftShader, --disable-gpu):

- load: the page's clock (ms since navigation) when the figure is drawn at its
  first step, and the CPU time of all Chromium processes for it;
- camera step: Plotly.relayout of the camera eye (turned by 15 degrees), then
  animation frames until the scene has issued its draw calls (counted by
  wrapping the WebGL context's drawArrays/drawElements: a frame that draws
  nothing is not a rendered step), then a 1-pixel readPixels, which returns
  only when the software rasteriser has finished the frame. Median and max;
- CPU per camera step: the CPU time of all Chromium processes over the turn,
  divided by its steps (less sensitive to the other work on the machine);
- slider step: the slider's handler (the page's relsceneShow(k)) for three
  steps, until the scene has drawn the step as above; median.

The 'smooth' criterion stated in docs/viewer.md: a camera step within 100 ms
(10 frames a second while dragging). Software rendering on a shared 2-core
machine does not meet it for the larger pages; the figures are upper bounds
for a browser with a GPU. Prints a Markdown table and one JSON line per page.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from relscene.browser import Chromium
from relscene.viewer_page import DIV_ID

GD = f"document.getElementById('{DIV_ID}')"
READY = f"(function (g) {{ return g && g._fullLayout && g.querySelector('canvas') && g.getAttribute('data-step'); }})({GD})"
# installed once per page: a count of the scene's WebGL draw calls, and window.relsceneDrawn(d0), which resolves when
# an animation frame has drawn since the count was d0 (at most 30 frames) and the rasteriser has finished it
DRAWN = """
(function (g) {
  var gl = g._fullLayout.scene._scene.glplot.gl, px = new Uint8Array(4);
  if (gl.relsceneDraws === undefined) {
    gl.relsceneDraws = 0;
    ['drawArrays', 'drawElements'].forEach(function (f) {
      var own = gl[f].bind(gl);
      gl[f] = function () { gl.relsceneDraws++; return own.apply(null, arguments); };
    });
  }
  window.relsceneDraws = function () { return gl.relsceneDraws; };
  window.relsceneDrawn = function (d0) {
    return new Promise(function (resolve) {
      (function next(left) {
        requestAnimationFrame(function () {
          if (gl.relsceneDraws === d0 && left > 0) return next(left - 1);
          gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
          resolve(gl.relsceneDraws > d0);
        });
      })(30);
    });
  };
  return 1;
})
"""
TURN = """
(function (g, n, degrees) {
  var eye = g._fullLayout.scene.camera.eye, r = Math.hypot(eye.x, eye.y), z = eye.z, a0 = Math.atan2(eye.y, eye.x), out = [];
  var chain = Promise.resolve();
  for (var s = 1; s <= n; s++) (function (s) {
    chain = chain.then(function () {
      var t0 = performance.now(), a = a0 + s * degrees * Math.PI / 180, d0 = relsceneDraws();
      return Plotly.relayout(g, {'scene.camera.eye': {x: r * Math.cos(a), y: r * Math.sin(a), z: z}})
        .then(function () { return relsceneDrawn(d0); })
        .then(function (ok) { out.push(ok ? performance.now() - t0 : null); });
    });
  })(s);
  return chain.then(function () { return out; });
})
"""
SLIDER = f"""
(function (g) {{
  var s = g.layout.sliders && g.layout.sliders[0];
  var n = s ? s.steps.length : g.relsceneSlider ? +g.relsceneSlider.max : 0;  // Plotly's slider, or a long plan's range input
  if (!n) return [];
  var ks = [Math.max(1, Math.floor(n / 4)), Math.ceil(n / 2), n], out = [], chain = Promise.resolve();
  ks.forEach(function (k) {{
    chain = chain.then(function () {{
      var t0 = performance.now(), d0 = relsceneDraws();
      return g.relsceneShow(k).then(function () {{ return relsceneDrawn(d0); }}).then(function () {{ out.push(performance.now() - t0); }});
    }});
  }});
  return chain.then(function () {{ return g.relsceneShow(1); }}).then(function () {{ return out; }});
}})({GD})
"""


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a process and all its descendants (Linux /proc)."""
    children: dict[int, list[int]] = {}
    used: dict[int, float] = {}
    tick = os.sysconf("SC_CLK_TCK")
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            text = Path(f"/proc/{d}/stat").read_text()
        except OSError:
            continue
        f = text[text.rindex(")") + 2 :].split()
        children.setdefault(int(f[1]), []).append(int(d))
        used[int(d)] = (int(f[11]) + int(f[12])) / tick
    total, todo = 0.0, [pid]
    while todo:
        p = todo.pop()
        total += used.get(p, 0.0)
        todo += children.get(p, [])
    return total


def measure(path: str | Path, loads: int = 2, steps: int = 24) -> dict:
    """File size; load, camera-step and slider-step times of one page in headless Chromium (ms, the page's clock)."""
    out = {"page": Path(path).name, "bytes": os.path.getsize(path), "loads": []}
    with Chromium(width=1200, height=800, timeout_s=900) as c:
        for _ in range(loads):
            c0 = cpu_seconds(c._proc.pid)
            c.open(path)
            drawn = c.wait_for(READY)
            out["loads"].append({"drawn_ms": round(drawn), "cpu_s": round(cpu_seconds(c._proc.pid) - c0, 1)})
        c.evaluate(f"{DRAWN}({GD})")
        c0 = cpu_seconds(c._proc.pid)
        turn = c.evaluate(f"{TURN}({GD}, {steps}, 15)")
        out["camera_step_cpu_ms"] = round(1000 * (cpu_seconds(c._proc.pid) - c0) / steps)  # all Chromium processes, per step
        done = [t for t in turn if t is not None]
        out["camera_steps_drawn"] = f"{len(done)}/{len(turn)}"
        out["camera_step_ms_median"] = round(statistics.median(done)) if done else None
        out["camera_step_ms_max"] = round(max(done)) if done else None
        slider = c.evaluate(SLIDER)
        out["slider_step_ms_median"] = round(statistics.median(slider)) if slider else None
    out["drawn_ms_median"] = round(statistics.median(x["drawn_ms"] for x in out["loads"]))
    return out


def build(n: int, folder: Path) -> tuple[Path, float]:
    """(the page of a container of n cartons with its plan, the seconds `relscene show` took)."""
    scene, page = folder / f"container{n}.yaml", folder / f"container{n}.html"
    subprocess.run(["relscene", "generate", "--kind", "container", "--blocks", str(n), "--seed", "0", "-o", str(scene)], check=True,
                   stdout=subprocess.DEVNULL)  # fmt: skip
    t0 = time.perf_counter()
    subprocess.run(["relscene", "show", str(scene), "--html", str(page), "--plan", "--jobs", "1"], check=True, stdout=subprocess.DEVNULL)
    return page, time.perf_counter() - t0


def table(rows: list[dict]) -> str:
    head = "| cartons | file | `show` (analysis, plan, page) | drawn at load (per load) | camera step median / max | CPU per camera step "
    head += "| slider step |"
    lines = [head, "| ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for r in rows:
        loads = ", ".join(f"{x['drawn_ms'] / 1000:.1f} s" for x in r["loads"])
        slider = f"{r['slider_step_ms_median']} ms" if r["slider_step_ms_median"] is not None else "-"
        show = f"{r['show_s']:.1f} s" if "show_s" in r else "-"
        lines.append(
            f"| {r.get('cartons', '-')} | {r['bytes'] / 1e6:.1f} MB | {show} | {loads} "
            f"| {r['camera_step_ms_median']} / {r['camera_step_ms_max']} ms ({r['camera_steps_drawn']}) "
            f"| {r['camera_step_cpu_ms']} ms | {slider} |"
        )
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[100, 500, 2000], help="cartons per container (default 100 500 2000)")
    p.add_argument("--page", help="measure this page only")
    p.add_argument("--loads", type=int, default=2, help="page loads to time (default 2)")
    p.add_argument("--steps", type=int, default=24, help="camera steps of 15 degrees (default 24)")
    p.add_argument("--keep", help="write the scenes and pages into this folder (default: a temporary one)")
    args = p.parse_args()
    start = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    print(f"# {start}, load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", file=sys.stderr)
    rows = []
    if args.page:
        rows.append(measure(args.page, args.loads, args.steps))
        print(json.dumps(rows[-1]), file=sys.stderr)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(args.keep or tmp)
            folder.mkdir(parents=True, exist_ok=True)
            for n in args.sizes:
                page, show_s = build(n, folder)
                rows.append({"cartons": n, "show_s": round(show_s, 1), **measure(page, args.loads, args.steps)})
                print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    print(table(rows))
    print(f"\nmeasured {start}; load average at the end {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
