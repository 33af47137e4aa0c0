"""How fast a page of `relscene show --html` loads and turns in headless Chromium (docs/viewer.md).

Usage, after `relscene show SCENE.yaml --html PAGE.html [--plan]`:

    python benchmarks/viewer.py PAGE.html [--loads 3]

prints, as one JSON line: the file size; per load, the page's clock (ms since
its navigation began) when the HTML was parsed (Plotly's JavaScript included)
and when the figure was drawn with its hover texts and, with a plan, its first
step; the time of a turn of the camera (36 steps of 10 degrees, each waited for
until the next animation frame, as the scene's mouse handler would draw it);
and, with a plan, the time to draw a step through the slider's handler.
Chromium renders WebGL in software here (--disable-gpu, SwiftShader): a
desktop browser with a GPU turns faster.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics

from relscene.browser import Chromium
from relscene.viewer_page import DIV_ID

GD = f"document.getElementById('{DIV_ID}')"
READY = f"(function (g) {{ return g && g._fullLayout && g.querySelector('canvas') && g.getAttribute('data-step'); }})({GD})"
TURN = f"""
(function (g) {{
  var eye = g._fullLayout.scene.camera.eye, r = Math.hypot(eye.x, eye.y), z = eye.z, a0 = Math.atan2(eye.y, eye.x), times = [];
  function frame() {{ return new Promise(function (resolve) {{ requestAnimationFrame(function () {{ resolve(); }}); }}); }}
  var chain = Promise.resolve();
  for (var n = 1; n <= 36; n++) (function (n) {{
    chain = chain.then(function () {{
      var t0 = performance.now(), a = a0 + n * Math.PI / 18;
      return Plotly.relayout(g, {{'scene.camera.eye': {{x: r * Math.cos(a), y: r * Math.sin(a), z: z}}}})
        .then(frame).then(function () {{ times.push(performance.now() - t0); }});
    }});
  }})(n);
  return chain.then(function () {{ return times; }});
}})({GD})
"""
STEP = f"""
(function (g) {{
  var s = g.layout.sliders && g.layout.sliders[0];
  if (!s) return null;
  var k = Math.ceil(s.steps.length / 2), t0 = performance.now();
  return g.relsceneShow(k).then(function () {{ return performance.now() - t0; }});
}})({GD})
"""


def measure(path: str, loads: int = 3) -> dict:
    """File size and load, turn and step times of one page (ms, the page's clock)."""
    out = {"page": os.path.basename(path), "bytes": os.path.getsize(path), "loads": []}
    with Chromium(width=1200, height=800, timeout_s=600) as c:
        for _ in range(loads):
            c.open(path)
            drawn = c.wait_for(READY)
            parsed = c.evaluate("performance.getEntriesByType('navigation')[0].domContentLoadedEventEnd")
            out["loads"].append({"parsed_ms": round(parsed), "drawn_ms": round(drawn)})
        turn = c.evaluate(TURN)
        out["turn_ms_per_frame_median"] = round(statistics.median(turn), 1)
        out["turn_ms_per_frame_max"] = round(max(turn), 1)
        step = c.evaluate(STEP)
        out["step_ms"] = None if step is None else round(step)
        out["drawn_ms_median"] = statistics.median(x["drawn_ms"] for x in out["loads"])
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("page", help="an HTML page of relscene show --html")
    p.add_argument("--loads", type=int, default=3, help="page loads to time (default 3)")
    args = p.parse_args()
    print(json.dumps(measure(args.page, args.loads)))


if __name__ == "__main__":
    main()
