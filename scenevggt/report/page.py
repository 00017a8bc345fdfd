"""One self-contained HTML page: Plotly's own offline bundle and the figures inlined, no network request.

Why Plotly: it is the interactive plotting library already installed (open3d depends on it), it draws
both the 2-D panels and a rotatable 3-D view of the map with one API, and its Python side turns numpy
arrays into compact typed arrays. Its bundle is 4.8 MB of JavaScript, so the page carries it, and the
figures, gzip-compressed and base64-encoded (~2 MB); a few lines of script inflate them with the
browser's own DecompressionStream (every current browser has it) and hand them to Plotly. The output is
deterministic: same data, same bytes.

Figures are drawn when they come near the window (an IntersectionObserver), not all at once: a big run's
3-D view alone costs seconds of WebGL work, and the first view of the page (summary and top view) should
not wait for panels nobody has scrolled to. Each plot box gets its figure's height up front, so the page
does not jump when a figure arrives. body[data-rendered] is set once the figures in the first view are
drawn; each drawn box gets data-drawn, and body[data-all-drawn] is set when none is left. Printing (the
beforeprint event, or print media) draws every figure left at once, so a printed page has no empty boxes.
"""

from __future__ import annotations

import base64
import gzip
from functools import lru_cache
from html import escape

from .figures import Panel

CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:0;background:#f4f5f7;color:#222}
header{background:#263238;color:#fff;padding:14px 24px}header h1{margin:0;font-size:20px}
main{max-width:1200px;margin:0 auto;padding:12px 24px}
section{background:#fff;border-radius:6px;box-shadow:0 1px 3px rgba(0,0,0,.15);margin:14px 0;padding:12px 16px}
h2{font-size:17px;margin:4px 0 10px}table{border-collapse:collapse;font-size:14px}
th,td{padding:3px 10px;text-align:left;border-bottom:1px solid #eee;vertical-align:top}
tr.pass td:last-child{color:#1b7f2a;font-weight:600}tr.fail td:last-child{color:#c62828;font-weight:600}
.note{color:#555;font-style:italic;font-size:13px}pre{font-size:12px;white-space:pre-wrap;margin:2px 0}
ol.spoken li{margin:4px 0}#status{color:#c62828}
.plot:empty{background:#fafafa;color:#777;font-style:italic;font-size:13px}
.plot:empty::before{content:"drawn when scrolled into view";display:block;padding:16px}
"""
MARGIN_PX = 200  # a figure this close to the window is drawn already, so it is usually there when seen

LOADER = """
async function inflate(id) {
  const text = atob(document.getElementById(id).textContent.trim());
  const bytes = new Uint8Array(text.length);
  for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("gzip"));
  return await new Response(stream).text();
}
function failed(err) {
  document.getElementById("status").textContent = "the figures could not be drawn: " + err;
  document.body.dataset.rendered = "error";
  console.error(err);
}
(async () => {
  const lib = document.createElement("script");
  lib.textContent = await inflate("plotly-gz");
  document.head.appendChild(lib);
  const waiting = new Map(JSON.parse(await inflate("figures-gz")).map(f => [f.div, f.figure]));
  let queue = Promise.resolve();  // one figure at a time, in the order they are asked for
  const plot = (div, figure) => Plotly.newPlot(div, figure.data, figure.layout, {responsive: true, displaylogo: false})
    .then(() => {
      document.getElementById(div).dataset.drawn = "ok";
      if (!waiting.size) document.body.dataset.allDrawn = "ok";
    });
  const draw = div => {
    const figure = waiting.get(div);
    if (!figure) return queue;
    waiting.delete(div);
    const drawn = queue.then(() => plot(div, figure));
    queue = drawn.catch(() => {});  // a figure that fails is reported (below), the next ones are still drawn
    return drawn;
  };
  const near = div => {
    const box = document.getElementById(div).getBoundingClientRect();
    return box.top < innerHeight + MARGIN_PX && box.bottom > -MARGIN_PX;
  };
  await Promise.all([...waiting.keys()].filter(near).map(draw));
  document.getElementById("status").textContent = "";
  document.body.dataset.rendered = "ok";
  const seen = new IntersectionObserver(entries => entries.filter(e => e.isIntersecting).forEach(e => {
    seen.unobserve(e.target);
    draw(e.target.id).catch(failed);
  }), {rootMargin: MARGIN_PX + "px 0px"});
  for (const div of waiting.keys()) seen.observe(document.getElementById(div));
  const drawAllForPrint = () => {  // printing lays the page out at once, so nothing may wait to be scrolled to
    for (const [div, figure] of [...waiting]) {
      waiting.delete(div);
      seen.unobserve(document.getElementById(div));
      plot(div, figure).catch(failed);
    }
  };
  addEventListener("beforeprint", drawAllForPrint);
  matchMedia("print").addEventListener("change", e => { if (e.matches) drawAllForPrint(); });
})().catch(failed);
""".replace("MARGIN_PX", str(MARGIN_PX))


def _b64gz(data: bytes) -> str:
    return base64.b64encode(gzip.compress(data, compresslevel=9, mtime=0)).decode("ascii")


UMD_FACTORY = ('? self : this, () => {\n', 'return Plotly;\n}));')  # how Plotly's bundle hands over its body


def eager_factory(js: str) -> str:
    """The bundle with its factory (the whole 4.8 MB library body, an arrow function passed to the UMD wrapper)
    in parentheses. V8 compiles a parenthesised function at once instead of pre-parsing it and parsing it again
    when it is called: measured 0.2 s less browser CPU per page load here, in each of 4 paired visits. A bundle
    of another shape is returned unchanged."""
    head, tail = UMD_FACTORY
    code = js.rstrip()
    if js.count(head) != 1 or not code.endswith(tail):
        return js
    body = code.removesuffix(tail).replace(head, head.replace("() =>", "(() =>"))
    return body + tail.replace("}));", "})));") + js[len(code):]


@lru_cache(maxsize=1)
def plotly_bundle() -> str:
    """Plotly's offline bundle (from the installed Python package), compressed for the page."""
    from plotly.offline import get_plotlyjs

    return _b64gz(eager_factory(get_plotlyjs()).encode("utf-8"))


def _figures_json(panels: list[Panel]) -> bytes:
    import plotly.io as pio

    parts = [f'{{"div":"plot-{p.key}","figure":{pio.to_json(p.figure, validate=False, engine="json")}}}'
             for p in panels if p.figure is not None]
    return ("[" + ",".join(parts) + "]").encode("utf-8")


def _section(panel: Panel) -> str:
    note = f"<p class='note'>{escape(panel.note)}</p>" if panel.note else ""
    if panel.figure is None:
        return (f"<section id='{panel.key}'><h2>{escape(panel.title)}</h2>{note or ''}"
                f"<p class='note'>left out</p></section>")
    height = _figure_height(panel.figure)
    return (f"<section id='{panel.key}'>{note}<div class='plot' id='plot-{panel.key}' style='height:{height}px'></div>"
            f"{panel.html}</section>")


def _figure_height(figure) -> int:
    """The height the figure asks for (Plotly's default 450 when it asks for none), reserved before it is drawn."""
    layout = figure["layout"] if isinstance(figure, dict) else figure.layout.to_plotly_json()
    return int(layout.get("height") or 450)


def build_page(title: str, summary: str, panels: list[Panel], summary_title: str = "Summary") -> str:
    """The whole page as one string (the caller writes it atomically)."""
    body = "".join(_section(p) for p in panels)
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        f"<meta name='viewport' content='width=device-width,initial-scale=1'><title>{escape(title)}</title>"
        f"<style>{CSS}</style></head><body>"
        f"<header><h1>{escape(title)}</h1></header><main>"
        "<p id='status'>drawing the figures (needs JavaScript) ...</p>"
        f"<section id='summary'><h2>{escape(summary_title)}</h2>{summary}</section>{body}</main>"
        f"<script type='application/octet-stream' id='plotly-gz'>{plotly_bundle()}</script>"
        f"<script type='application/octet-stream' id='figures-gz'>{_b64gz(_figures_json(panels))}</script>"
        f"<script>{LOADER}</script></body></html>"
    )
