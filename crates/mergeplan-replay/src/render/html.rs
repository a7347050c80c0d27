//! The replay page: one self-contained HTML file (no network, no external script, style or
//! font) with the replay's view as SVG (the GIF's display list, written as SVG elements),
//! play / pause, step buttons, a time slider, the estimation chart with a cursor at the
//! current time, and a table of every vehicle's state at the current step (the vehicles also
//! show it on hover). A URL fragment `#t=3.2` opens the page at that time; `#step=25` moves
//! the slider to step 25 as a user would (it sets the slider and fires its `input` event,
//! which is how the browser test advances it).
//!
//! Every step is embedded: the page carries, per drawn frame, its time, the SVG of its
//! vehicles and header, and its vehicles' states as JSON (in a `<script
//! type="application/json">` block, with `<`, `>` and `&` escaped so no markup can appear in
//! it).

use super::layout::{
    self, Anchor, BACKGROUND, FrameLayers, Geometry, Prim, Rgb, corners, footer_layer,
    frame_layers, road_layer,
};
use super::{Animation, ReplayError, ReplayOptions, Vehicle};
use serde::Serialize;
use std::fmt::Write as _;

/// XML-escapes text.
fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            _ => o.push(ch),
        }
    }
    o
}

fn pts(points: &[(f64, f64)], dx: f64) -> String {
    let mut s = String::with_capacity(points.len() * 12);
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            s.push(' ');
        }
        let _ = write!(s, "{:.1},{:.1}", p.0 + dx, p.1);
    }
    s
}

/// The primitives as SVG elements.
pub(crate) fn svg_prims(prims: &[Prim], out: &mut String) {
    for p in prims {
        match p {
            Prim::Poly { pts: q, fill } => {
                let _ = write!(
                    out,
                    r#"<polygon points="{}" fill="{}"/>"#,
                    pts(q, 0.0),
                    fill.hex()
                );
            }
            Prim::Line {
                pts: q,
                color,
                width,
            } => {
                let _ = write!(
                    out,
                    r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="{width:.1}" stroke-linejoin="round"/>"#,
                    pts(q, 0.0),
                    color.hex()
                );
            }
            Prim::Text {
                at,
                text,
                size,
                color,
                anchor,
                bold,
            } => {
                if text.is_empty() {
                    continue;
                }
                let a = match anchor {
                    Anchor::Left => "start",
                    Anchor::Center => "middle",
                    Anchor::Right => "end",
                };
                let weight = if *bold { r#" font-weight="bold""# } else { "" };
                let _ = write!(
                    out,
                    r#"<text x="{:.1}" y="{:.1}" font-size="{size}" fill="{}" text-anchor="{a}" dominant-baseline="central"{weight}>{}</text>"#,
                    at.0,
                    at.1,
                    color.hex(),
                    esc(text)
                );
            }
        }
    }
}

/// A vehicle's state as one line of text (hover and tests).
pub(crate) fn state_text(v: &Vehicle) -> String {
    let mut s = format!(
        "{}: x {:.2} m, y {:.2} m, heading {:.2}°, v {:.2} m/s, a {:.2} m/s²",
        v.id,
        v.x,
        v.y,
        v.heading.to_degrees(),
        v.v,
        v.a
    );
    if let Some(e) = v.estimate {
        let _ = write!(s, ", ĉ {:.3} [{:.2}, {:.2}]", e.mean, e.q05, e.q95);
    }
    if let Some(c) = v.c_true {
        let _ = write!(s, ", true c {c}");
    }
    for (k, val) in &v.info {
        let _ = write!(s, ", {k} {val}");
    }
    s
}

/// The per-frame vehicle fragment: the display list plus an invisible hover area with the
/// state on each vehicle.
fn vehicles_svg(scene: &Animation, geo: &Geometry, i: usize, layers: &FrameLayers) -> String {
    let mut s = String::new();
    svg_prims(&layers.road, &mut s);
    let f = &scene.frames[i];
    let cam = Geometry::camera_x(f);
    for v in &f.vehicles {
        let c: Vec<(f64, f64)> = corners(v)
            .iter()
            .map(|&(x, y)| geo.road_pixel(cam, x, y))
            .collect();
        let _ = write!(
            s,
            r#"<polygon class="hit" points="{}"><title>{}</title></polygon>"#,
            pts(&c, 0.0),
            esc(&state_text(v))
        );
    }
    s
}

/// Chart geometry: plot area in px and the time range.
#[derive(Serialize)]
struct ChartMap {
    x0: f64,
    x1: f64,
    t0: f64,
    t1: f64,
}

fn nice_step(span: f64) -> f64 {
    [0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0]
        .into_iter()
        .find(|s| span / s <= 12.0)
        .unwrap_or(1000.0)
}

const BAND_FILL: &str = "#8cb9e1";
const MEAN_LINE: &str = "#1f77b4";

/// The estimation chart (SVG) and its time-to-pixel map: the 90 % band and the mean of every
/// estimated vehicle, the true c, the events as dashed lines, a cursor; the legend above the
/// plot area, off the curves.
fn chart_svg(scene: &Animation, width: f64) -> (String, ChartMap) {
    let h = 250.0;
    let (x0, x1, y0, y1) = (62.0, width - 24.0, 58.0, h - 42.0);
    let t0 = scene.frames[0].time;
    let t1 = scene
        .frames
        .last()
        .map_or(t0, |f| f.time)
        .max(t0 + scene.frame_dt);
    let tx = |t: f64| x0 + (t - t0) / (t1 - t0) * (x1 - x0);
    let cy = |c: f64| y1 - c.clamp(0.0, 1.0) * (y1 - y0);
    let mut s = format!(
        r#"<svg id="chart" width="{width}" height="{h}" viewBox="0 0 {width} {h}" role="img"><rect width="{width}" height="{h}" fill="{}"/>"#,
        Rgb(252, 252, 250).hex()
    );
    // Grid and axes.
    for k in 0..=4 {
        let c = k as f64 / 4.0;
        let _ = write!(
            s,
            r##"<line x1="{x0}" x2="{x1}" y1="{y:.1}" y2="{y:.1}" stroke="#e4e4e4"/><text x="{tx:.1}" y="{y:.1}" font-size="12" text-anchor="end" dominant-baseline="central" fill="#444">{c}</text>"##,
            y = cy(c),
            tx = x0 - 6.0
        );
    }
    let step = nice_step(t1 - t0);
    let mut t = (t0 / step).ceil() * step;
    while t <= t1 + 1e-9 {
        let _ = write!(
            s,
            r##"<line x1="{x:.1}" x2="{x:.1}" y1="{y1}" y2="{yt}" stroke="#444"/><text x="{x:.1}" y="{yl}" font-size="12" text-anchor="middle" dominant-baseline="central" fill="#444">{t}</text>"##,
            x = tx(t),
            yt = y1 + 4.0,
            yl = y1 + 14.0
        );
        t += step;
    }
    let _ = write!(
        s,
        r##"<polyline points="{x0},{y0} {x0},{y1} {x1},{y1}" fill="none" stroke="#444"/><text x="{xm:.1}" y="{yd}" font-size="13" text-anchor="middle" fill="#333">simulation time (s)</text><text x="16" y="{ym:.1}" font-size="13" text-anchor="middle" fill="#333" transform="rotate(-90 16 {ym:.1})">estimated cooperation ĉ</text>"##,
        xm = 0.5 * (x0 + x1),
        yd = h - 6.0,
        ym = 0.5 * (y0 + y1)
    );
    // Series per estimated vehicle, in order of first appearance.
    let mut ids: Vec<&str> = Vec::new();
    for f in &scene.frames {
        for v in &f.vehicles {
            if (v.estimate.is_some() || v.c_true.is_some()) && !ids.contains(&v.id.as_str()) {
                ids.push(&v.id);
            }
        }
    }
    let mut any_estimate = false;
    for id in &ids {
        let series: Vec<(f64, &Vehicle)> = scene
            .frames
            .iter()
            .filter_map(|f| f.vehicles.iter().find(|v| v.id == *id).map(|v| (f.time, v)))
            .collect();
        let est: Vec<(f64, super::Band)> = series
            .iter()
            .filter_map(|(t, v)| v.estimate.map(|e| (*t, e)))
            .collect();
        if !est.is_empty() {
            any_estimate = true;
            let band: Vec<(f64, f64)> = est
                .iter()
                .map(|(t, e)| (tx(*t), cy(e.q95)))
                .chain(est.iter().rev().map(|(t, e)| (tx(*t), cy(e.q05))))
                .collect();
            let mean: Vec<(f64, f64)> = est.iter().map(|(t, e)| (tx(*t), cy(e.mean))).collect();
            let _ = write!(
                s,
                r#"<polygon points="{}" fill="{BAND_FILL}" fill-opacity="0.55"/><polyline points="{}" fill="none" stroke="{MEAN_LINE}" stroke-width="2.5"/>"#,
                pts(&band, 0.0),
                pts(&mean, 0.0)
            );
        }
        if let Some((_, v)) = series.first()
            && let Some(c) = v.c_true
        {
            let _ = write!(
                s,
                r#"<line x1="{x0}" x2="{x1}" y1="{y:.1}" y2="{y:.1}" stroke="{}" stroke-width="2.5"/>"#,
                layout::ALERT.hex(),
                y = cy(c)
            );
        }
    }
    if !any_estimate {
        let _ = write!(
            s,
            r##"<text x="{:.1}" y="{:.1}" font-size="14" text-anchor="middle" fill="#555">no cooperation estimate: this strategy has no estimator</text>"##,
            0.5 * (x0 + x1),
            0.5 * (y0 + y1)
        );
    }
    for (k, ev) in scene.events.iter().enumerate() {
        let x = tx(ev.time);
        let _ = write!(
            s,
            r##"<line x1="{x:.1}" x2="{x:.1}" y1="{y0}" y2="{y1}" stroke="#333" stroke-width="1.5" stroke-dasharray="5,4"/><text x="{xt:.1}" y="{yt:.1}" font-size="12" fill="#333">{} {:.2} s</text>"##,
            esc(&ev.label),
            ev.time,
            xt = x + 4.0,
            yt = y0 + 12.0 + 14.0 * k as f64
        );
    }
    // Legend above the plot area; `LX` and `LE` are the swatch's left and right ends.
    let ly = 22.0;
    let alert = layout::ALERT.hex();
    let entries = [
        (
            format!(
                r#"<rect x="LX" y="{}" width="20" height="12" fill="{BAND_FILL}" fill-opacity="0.55"/>"#,
                ly - 6.0
            ),
            "90 % band (q05–q95)",
        ),
        (
            format!(
                r#"<line x1="LX" x2="LE" y1="{ly}" y2="{ly}" stroke="{MEAN_LINE}" stroke-width="2.5"/>"#
            ),
            "estimate ĉ (posterior mean)",
        ),
        (
            format!(
                r#"<line x1="LX" x2="LE" y1="{ly}" y2="{ly}" stroke="{alert}" stroke-width="2.5"/>"#
            ),
            "true c",
        ),
        (
            format!(
                r##"<line x1="LX" x2="LE" y1="{ly}" y2="{ly}" stroke="#333" stroke-width="1.5" stroke-dasharray="5,4"/>"##
            ),
            "events (merge, hard brake)",
        ),
        (
            format!(
                r##"<line x1="LX" x2="LE" y1="{ly}" y2="{ly}" stroke="#000" stroke-width="2"/>"##
            ),
            "now",
        ),
    ];
    let mut lx = x0;
    for (swatch, text) in entries {
        let swatch = swatch
            .replace("LX", &format!("{lx:.1}"))
            .replace("LE", &format!("{:.1}", lx + 20.0));
        let _ = write!(
            s,
            r##"{swatch}<text x="{:.1}" y="{ly}" font-size="12" dominant-baseline="central" fill="#333">{}</text>"##,
            lx + 26.0,
            esc(text)
        );
        lx += 26.0 + text.chars().count() as f64 * 7.0 + 18.0;
    }
    let _ = write!(
        s,
        r##"<line id="cursor" x1="{x0}" x2="{x0}" y1="{yc}" y2="{y1}" stroke="#000" stroke-width="2"/></svg>"##,
        yc = y0 - 6.0
    );
    (s, ChartMap { x0, x1, t0, t1 })
}

/// What the page's script reads.
#[derive(Serialize)]
struct PageData<'a> {
    frame_dt: f64,
    speed: f64,
    times: Vec<f64>,
    shift: Vec<f64>,
    header: Vec<String>,
    vehicles_svg: Vec<String>,
    states: Vec<&'a [Vehicle]>,
    chart: ChartMap,
}

const STYLE: &str = "body{font-family:'DejaVu Sans',Verdana,Arial,sans-serif;margin:16px;color:#222;background:#fff}\
h1{font-size:18px;margin:0 0 8px 0}\
#controls{display:flex;gap:8px;align-items:center;margin:6px 0}\
#controls button{font-size:14px;padding:3px 10px}\
#slider{flex:1}\
#clock{font-variant-numeric:tabular-nums;min-width:15em}\
svg{display:block}\
.hit{fill:#000;fill-opacity:0;cursor:help}\
.hit:hover{fill-opacity:0.18}\
#chart{cursor:pointer;margin-top:6px}\
table{border-collapse:collapse;margin-top:8px;font-size:13px;font-variant-numeric:tabular-nums}\
td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}\
th{background:#f2f2f2}\
td:first-child,td:last-child{text-align:left}\
p.note{font-size:12px;color:#555}";

/// The page's script. It must stay free of URLs and of two slashes in a row (the page is
/// checked for both), so it has no line comments.
const SCRIPT: &str = r#"(function () {
  var R = JSON.parse(document.getElementById('replay-data').textContent);
  var n = R.times.length, i = 0, timer = null;
  var $ = function (id) { return document.getElementById(id); };
  var slider = $('slider'), clock = $('clock'), road = $('road'), veh = $('veh'), hdr = $('hdr');
  var cursor = $('cursor'), rows = $('rows'), play = $('play'), speed = $('speed'), chart = $('chart');
  var num = function (x, d) { return (x === null || x === undefined) ? '' : Number(x).toFixed(d); };
  function table(k) {
    rows.textContent = '';
    R.states[k].slice().sort(function (a, b) { return (b.ego ? 1 : 0) - (a.ego ? 1 : 0); }).forEach(function (v) {
      var tr = document.createElement('tr');
      var est = v.estimate ? num(v.estimate.mean, 3) + ' [' + num(v.estimate.q05, 2) + ', ' + num(v.estimate.q95, 2) + ']' : '';
      var info = v.info.map(function (p) { return p[0] + ' ' + p[1]; }).join(', ');
      [v.id, num(v.x, 2), num(v.y, 2), num(v.heading * 180 / Math.PI, 2), num(v.v, 2), num(v.a, 2), est,
       v.c_true === null ? '' : String(v.c_true), info].forEach(function (c) {
        var td = document.createElement('td'); td.textContent = c; tr.appendChild(td);
      });
      rows.appendChild(tr);
    });
  }
  function show(k) {
    i = Math.max(0, Math.min(n - 1, k));
    slider.value = String(i);
    road.setAttribute('transform', 'translate(' + R.shift[i] + ',0)');
    veh.innerHTML = R.vehicles_svg[i];
    hdr.innerHTML = R.header[i];
    clock.textContent = 't = ' + R.times[i].toFixed(2) + ' s, step ' + (i + 1) + ' of ' + n;
    var c = R.chart, x = c.x0 + (R.times[i] - c.t0) / (c.t1 - c.t0) * (c.x1 - c.x0);
    cursor.setAttribute('x1', x); cursor.setAttribute('x2', x);
    table(i);
    document.body.setAttribute('data-step', String(i));
  }
  function nearest(t) {
    var best = 0;
    for (var k = 0; k < n; k++) { if (Math.abs(R.times[k] - t) < Math.abs(R.times[best] - t)) best = k; }
    return best;
  }
  function stop() { if (timer !== null) { clearInterval(timer); timer = null; } play.textContent = 'Play'; }
  function start() {
    if (i >= n - 1) show(0);
    var stride = n > 1 ? (R.times[1] - R.times[0]) : R.frame_dt;
    timer = setInterval(function () { if (i >= n - 1) { stop(); } else { show(i + 1); } },
                        1000 * stride / Number(speed.value));
    play.textContent = 'Pause';
  }
  play.addEventListener('click', function () { if (timer !== null) stop(); else start(); });
  $('prev').addEventListener('click', function () { stop(); show(i - 1); });
  $('next').addEventListener('click', function () { stop(); show(i + 1); });
  slider.addEventListener('input', function () { stop(); show(parseInt(slider.value, 10)); });
  speed.addEventListener('change', function () { if (timer !== null) { stop(); start(); } });
  chart.addEventListener('click', function (e) {
    var r = chart.getBoundingClientRect(), c = R.chart;
    stop(); show(nearest(c.t0 + (e.clientX - r.left - c.x0) / (c.x1 - c.x0) * (c.t1 - c.t0)));
  });
  document.addEventListener('keydown', function (e) {
    if (e.key === 'ArrowRight') { stop(); show(i + 1); }
    else if (e.key === 'ArrowLeft') { stop(); show(i - 1); }
    else if (e.key === ' ') { e.preventDefault(); if (timer !== null) stop(); else start(); }
  });
  function fromHash() {
    var m = /t=([0-9.]+)/.exec(window.location.hash);
    if (m) { stop(); show(nearest(parseFloat(m[1]))); }
    var k = /step=([0-9]+)/.exec(window.location.hash);
    if (k) { slider.value = k[1]; slider.dispatchEvent(new Event('input')); }
  }
  window.addEventListener('hashchange', fromHash);
  window.replayShow = function (t) { stop(); show(nearest(t)); };
  show(0);
  fromHash();
})();"#;

/// JSON safe inside a `<script>` element: no `<`, `>` or `&` characters (escaped as
/// `\u003c`, `\u003e`, `\u0026`, which are only possible inside JSON strings).
fn script_json<T: Serialize>(v: &T) -> Result<String, ReplayError> {
    let s = serde_json::to_string(v).map_err(|e| ReplayError::Encode(e.to_string()))?;
    Ok(s.replace('<', "\\u003c")
        .replace('>', "\\u003e")
        .replace('&', "\\u0026"))
}

/// The replay page of `scene`: frames as [`ReplayOptions::frame_indices`] picks them, played
/// at real time divided by `opts.speed` (changeable on the page).
pub fn html_page(scene: &Animation, opts: &ReplayOptions) -> Result<String, ReplayError> {
    opts.validate()?;
    scene.validate()?;
    let geo = Geometry::of(scene, opts);
    let road = road_layer(scene, &geo);
    let footer = footer_layer(scene, &geo);
    let picked = opts.frame_indices(scene.frames.len(), scene.frame_dt);
    let (w, h) = (geo.width, geo.height);

    let mut data = PageData {
        frame_dt: scene.frame_dt,
        speed: opts.speed,
        times: Vec::with_capacity(picked.len()),
        shift: Vec::with_capacity(picked.len()),
        header: Vec::with_capacity(picked.len()),
        vehicles_svg: Vec::with_capacity(picked.len()),
        states: Vec::with_capacity(picked.len()),
        chart: ChartMap {
            x0: 0.0,
            x1: 1.0,
            t0: 0.0,
            t1: 1.0,
        },
    };
    for &i in &picked {
        let layers = frame_layers(scene, &geo, i, opts.speed);
        let mut hdr = String::new();
        svg_prims(&layers.header, &mut hdr);
        data.times.push(scene.frames[i].time);
        data.shift.push((layers.shift * 10.0).round() / 10.0);
        data.header.push(hdr);
        data.vehicles_svg
            .push(vehicles_svg(scene, &geo, i, &layers));
        data.states.push(&scene.frames[i].vehicles);
    }
    let (chart, map) = chart_svg(scene, w as f64);
    data.chart = map;

    let mut road_svg = String::new();
    svg_prims(&road, &mut road_svg);
    let mut footer_svg = String::new();
    svg_prims(&footer, &mut footer_svg);

    let mut speeds = vec![0.25, 0.5, 1.0, 2.0, 4.0];
    if !speeds.contains(&opts.speed) {
        speeds.push(opts.speed);
        speeds.sort_by(f64::total_cmp);
    }
    let mut options = String::new();
    for s in speeds {
        let sel = if s == opts.speed {
            r#" selected="selected""#
        } else {
            ""
        };
        let _ = write!(options, r#"<option value="{s}"{sel}>{s}x</option>"#);
    }
    let title = esc(&scene.title);
    let last = picked.len().saturating_sub(1);
    let mut page = String::with_capacity(64 * 1024);
    let _ = write!(
        page,
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8"/>
<meta name="viewport" content="width=device-width, initial-scale=1"/>
<title>Replay: {title}</title>
<style>{STYLE}</style>
</head>
<body data-step="0">
<h1>Replay: {title}</h1>
<div id="controls">
<button id="play" type="button">Play</button>
<button id="prev" type="button">Step back</button>
<button id="next" type="button">Step</button>
<input id="slider" type="range" min="0" max="{last}" step="1" value="0" aria-label="time"/>
<span id="clock">t = {t0:.2} s</span>
<label>speed <select id="speed">{options}</select></label>
</div>
<svg id="view" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, Verdana, Arial, sans-serif" role="img">
<rect width="{w}" height="{h}" fill="{bg}"/>
<svg x="0" y="{top}" width="{w}" height="{rh}" viewBox="0 0 {w} {rh}" overflow="hidden">
<g id="road" transform="translate({shift0},0)">{road_svg}</g>
<g id="veh">{veh0}</g>
</svg>
<g id="hdr">{hdr0}</g>
<g id="ftr">{footer_svg}</g>
</svg>
{chart}
<table>
<thead><tr><th>vehicle</th><th>x (m)</th><th>y (m)</th><th>heading (°)</th><th>v (m/s)</th><th>a (m/s²)</th><th>ĉ [90 % band]</th><th>true c</th><th>more</th></tr></thead>
<tbody id="rows"></tbody>
</table>
<p class="note">Top-down, to scale; the camera follows the ego along the road. Hover over a vehicle for its state; the arrow keys step, space plays and pauses, a click on the chart jumps there; add #t=3.2 to the address to open at 3.2 s.</p>
<script type="application/json" id="replay-data">{json}</script>
<script>{SCRIPT}</script>
</body>
</html>
"#,
        t0 = data.times[0],
        bg = BACKGROUND.hex(),
        top = geo.header,
        rh = geo.road_height,
        shift0 = data.shift[0],
        veh0 = data.vehicles_svg[0],
        hdr0 = data.header[0],
        json = script_json(&data)?,
    );
    Ok(page)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn script_json_has_no_markup_characters_and_parses_back() {
        let v = vec!["</script><b>&".to_string()];
        let s = script_json(&v).unwrap();
        assert!(
            !s.contains('<') && !s.contains('>') && !s.contains('&'),
            "{s}"
        );
        let back: Vec<String> = serde_json::from_str(&s).unwrap();
        assert_eq!(back, v);
    }

    #[test]
    fn the_script_has_no_url_and_no_double_slash() {
        assert!(!SCRIPT.contains("//") && !SCRIPT.contains("http") && !STYLE.contains("url("));
    }
}
