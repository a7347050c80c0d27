//! The view of a scene as a display list: where each pixel of a frame goes, independent of
//! the output format. The GIF rasteriser and the SVG writer draw the same primitives, so the
//! animation and the page show the same view.
//!
//! Three layers: the road (static, drawn once at camera x = 0 and shifted per frame), the
//! vehicles and their marks (per frame, clipped to the road area), the header and footer
//! (per frame and static). Road-area primitives are in pixels relative to the road area's
//! top-left corner; header and footer primitives in pixels of the whole image.

use super::{Animation, Frame, ReplayOptions, Vehicle};

/// A colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// `#rrggbb`.
    pub fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }

    fn luminance(self) -> f64 {
        0.2126 * self.0 as f64 + 0.7152 * self.1 as f64 + 0.0722 * self.2 as f64
    }
}

/// Shades of the cooperation colour scale: few enough that every shade has its own entry
/// in the GIF's palette (exact colours, no dithering).
pub const C_SHADES: u32 = 16;

/// The colour of a cooperation level `c` (clamped to [0, 1]): red (0, never yields) through
/// yellow to green (1, always yields), in `C_SHADES` (16) steps.
///
/// ```
/// use mergeplan_replay::render::{Rgb, c_color};
/// assert_eq!(c_color(0.0), Rgb(215, 48, 39));
/// assert_eq!(c_color(1.0), Rgb(26, 152, 80));
/// assert_eq!(c_color(0.52), c_color(0.5)); // one shade: 15 steps of 1/15
/// assert_ne!(c_color(0.45), c_color(0.5));
/// ```
pub fn c_color(c: f64) -> Rgb {
    const STOPS: [(f64, f64, f64); 3] = [
        (215.0, 48.0, 39.0),
        (254.0, 224.0, 139.0),
        (26.0, 152.0, 80.0),
    ];
    let steps = (C_SHADES - 1) as f64;
    let q = (c.clamp(0.0, 1.0) * steps).round() / steps;
    let (a, b, t) = if q <= 0.5 {
        (STOPS[0], STOPS[1], q * 2.0)
    } else {
        (STOPS[1], STOPS[2], q * 2.0 - 1.0)
    };
    let mix = |x: f64, y: f64| (x + (y - x) * t).round() as u8;
    Rgb(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

pub(crate) const BACKGROUND: Rgb = Rgb(236, 238, 232);
pub(crate) const PANEL: Rgb = Rgb(252, 252, 250);
pub(crate) const ASPHALT: Rgb = Rgb(128, 128, 133);
pub(crate) const MARKING: Rgb = Rgb(255, 255, 255);
pub(crate) const INK: Rgb = Rgb(25, 25, 25);
pub(crate) const GREY_TEXT: Rgb = Rgb(70, 70, 70);
pub(crate) const NO_ESTIMATE: Rgb = Rgb(205, 205, 205);
pub(crate) const OUTLINE: Rgb = Rgb(20, 20, 20);
pub(crate) const ALERT: Rgb = Rgb(214, 39, 40);
pub(crate) const LINE_OK: Rgb = Rgb(50, 50, 50);
pub(crate) const ARROW: Rgb = Rgb(12, 60, 120);
pub(crate) const TRACK: Rgb = Rgb(235, 235, 235);
pub(crate) const BAND: Rgb = Rgb(95, 95, 95);
pub(crate) const LANDMARK: Rgb = Rgb(230, 170, 0);
/// The ego's colour.
pub const EGO: Rgb = Rgb(31, 119, 180);

/// Horizontal anchor of a text; texts are always centred vertically on their point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Anchor {
    Left,
    Center,
    Right,
}

/// One drawing primitive.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Prim {
    /// A filled polygon.
    Poly { pts: Vec<(f64, f64)>, fill: Rgb },
    /// An open polyline.
    Line {
        pts: Vec<(f64, f64)>,
        color: Rgb,
        width: f64,
    },
    /// A line of text.
    Text {
        at: (f64, f64),
        text: String,
        size: f64,
        color: Rgb,
        anchor: Anchor,
        bold: bool,
    },
}

impl Prim {
    fn text(
        at: (f64, f64),
        text: impl Into<String>,
        size: f64,
        color: Rgb,
        anchor: Anchor,
    ) -> Self {
        Prim::Text {
            at,
            text: text.into(),
            size,
            color,
            anchor,
            bold: false,
        }
    }

    fn bold(
        at: (f64, f64),
        text: impl Into<String>,
        size: f64,
        color: Rgb,
        anchor: Anchor,
    ) -> Self {
        let mut p = Self::text(at, text, size, color, anchor);
        if let Prim::Text { bold, .. } = &mut p {
            *bold = true;
        }
        p
    }

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64, fill: Rgb) -> Self {
        Prim::Poly {
            pts: vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1)],
            fill,
        }
    }

    fn line(a: (f64, f64), b: (f64, f64), color: Rgb, width: f64) -> Self {
        Prim::Line {
            pts: vec![a, b],
            color,
            width,
        }
    }

    /// The primitive's colours (for the GIF palette).
    pub(crate) fn color(&self) -> Rgb {
        match self {
            Prim::Poly { fill, .. } => *fill,
            Prim::Line { color, .. } | Prim::Text { color, .. } => *color,
        }
    }
}

/// Approximate advance width of DejaVu Sans text, px (for laying out legends).
fn text_width(text: &str, size: f64) -> f64 {
    text.chars().count() as f64 * size * 0.58
}

/// Where things go in the image: its size, its three bands and the world-to-pixel scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// Height of the header band, px.
    pub header: u32,
    /// Height of the road area under the header, px.
    pub road_height: u32,
    /// Pixels per metre (the same along x and y: to scale).
    pub scale: f64,
    /// World y shown at the vertical middle of the road area, m.
    pub y_centre: f64,
}

const HEADER: u32 = 50;
const FOOTER: u32 = 60;

impl Geometry {
    /// The geometry of `scene` drawn with `opts`: the road area is as tall as the band the
    /// vehicles use (with room for their marks), the scale the largest that shows
    /// `opts.view_length` m across and that band.
    pub fn of(scene: &Animation, opts: &ReplayOptions) -> Geometry {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for f in &scene.frames {
            for v in &f.vehicles {
                let r = 0.5 * v.length.hypot(v.width);
                lo = lo.min(v.y - r);
                hi = hi.max(v.y + r);
            }
        }
        if !lo.is_finite() {
            (lo, hi) = (-5.0, 5.0);
        }
        // Room for the estimate bar above and the command arrow below a vehicle.
        let (lo, hi) = (lo - 4.0, hi + 4.0);
        let width = opts.width;
        let across = width as f64 / opts.view_length;
        let road_height = ((hi - lo) * across).clamp(170.0, 480.0).round() as u32;
        let scale = across.min(road_height as f64 / (hi - lo));
        Geometry {
            width,
            height: HEADER + road_height + FOOTER,
            header: HEADER,
            road_height,
            scale,
            y_centre: 0.5 * (lo + hi),
        }
    }

    /// The camera's x in `frame`: the ego's, else the vehicles' mean, else 0.
    pub fn camera_x(frame: &Frame) -> f64 {
        if let Some(e) = frame.vehicles.iter().find(|v| v.ego) {
            return e.x;
        }
        let n = frame.vehicles.len();
        if n == 0 {
            0.0
        } else {
            frame.vehicles.iter().map(|v| v.x).sum::<f64>() / n as f64
        }
    }

    /// Pixel of world point `(x, y)` in the road area with the camera at `cam_x` (relative
    /// to the road area's top-left corner; add [`Geometry::header`] for image rows).
    pub fn road_pixel(&self, cam_x: f64, x: f64, y: f64) -> (f64, f64) {
        (
            0.5 * self.width as f64 + (x - cam_x) * self.scale,
            0.5 * self.road_height as f64 - (y - self.y_centre) * self.scale,
        )
    }

    /// Pixel of world point `(x, y)` in the whole image with the camera at `cam_x`.
    pub fn image_pixel(&self, cam_x: f64, x: f64, y: f64) -> (f64, f64) {
        let (px, py) = self.road_pixel(cam_x, x, y);
        (px, py + self.header as f64)
    }
}

/// The primitives of one frame.
pub(crate) struct FrameLayers {
    /// Header (image coordinates).
    pub header: Vec<Prim>,
    /// Vehicles and their marks (road-area coordinates).
    pub road: Vec<Prim>,
    /// Horizontal shift of the static road layer, px.
    pub shift: f64,
}

/// A line through points, m or px.
type Polyline = Vec<(f64, f64)>;

/// Left and right offset lines of a polyline at half-width `h` (normals from the
/// neighbouring points).
fn offsets(centre: &[(f64, f64)], h: f64) -> (Polyline, Polyline) {
    let n = centre.len();
    let mut left = Vec::with_capacity(n);
    let mut right = Vec::with_capacity(n);
    for i in 0..n {
        let (a, b) = (centre[i.saturating_sub(1)], centre[(i + 1).min(n - 1)]);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = dx.hypot(dy).max(1e-12);
        let (nx, ny) = (-dy / len, dx / len);
        let p = centre[i];
        left.push((p.0 + h * nx, p.1 + h * ny));
        right.push((p.0 - h * nx, p.1 - h * ny));
    }
    (left, right)
}

/// Distance from `p` to the polyline `line`.
fn distance_to(line: &[(f64, f64)], p: (f64, f64)) -> f64 {
    line.windows(2)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let l2 = dx * dx + dy * dy;
            let t = if l2 > 0.0 {
                (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (p.0 - a.0 - t * dx).hypot(p.1 - a.1 - t * dy)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Dashes along a polyline: `on` m drawn, `off` m skipped.
fn dashes(pts: &[(f64, f64)], on: f64, off: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let (mut drawing, mut left) = (true, on);
    for w in pts.windows(2) {
        let (mut a, b) = (w[0], w[1]);
        let mut seg = (b.0 - a.0).hypot(b.1 - a.1);
        while seg > 0.0 {
            let step = left.min(seg);
            let t = step / seg;
            let p = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            if drawing {
                if cur.is_empty() {
                    cur.push(a);
                }
                cur.push(p);
            }
            left -= step;
            seg -= step;
            a = p;
            if left <= 1e-9 {
                if drawing {
                    out.push(std::mem::take(&mut cur));
                }
                drawing = !drawing;
                left = if drawing { on } else { off };
            }
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out
}

/// The road in road-area pixels with the camera at x = 0: lane surfaces, edge lines (solid
/// on the road's border, dashed where an edge runs inside or along a later lane, left out
/// inside or along an earlier one), the landmarks.
pub(crate) fn road_layer(scene: &Animation, geo: &Geometry) -> Vec<Prim> {
    let px = |p: (f64, f64)| geo.road_pixel(0.0, p.0, p.1);
    let mut out = Vec::new();
    let edges: Vec<_> = scene
        .lanes
        .iter()
        .map(|l| offsets(&l.centre, 0.5 * l.width))
        .collect();
    for (l, (left, right)) in scene.lanes.iter().zip(&edges) {
        let _ = l;
        let pts = left
            .iter()
            .chain(right.iter().rev())
            .map(|&p| px(p))
            .collect();
        out.push(Prim::Poly { pts, fill: ASPHALT });
    }
    let line_w = (0.15 * geo.scale).max(1.5);
    for (i, (left, right)) in edges.iter().enumerate() {
        for edge in [left, right] {
            // Runs of segments by where their midpoints lie: 0 outside every other lane,
            // 1 inside a later lane (a lane line: dashed), 2 inside an earlier one (hidden).
            // An edge on another lane's edge counts as inside it (to 5 cm): two lanes side
            // by side share one lane line, as a main lane and its acceleration lane do.
            let mut runs: Vec<(u8, Vec<(f64, f64)>)> = Vec::new();
            for w in edge.windows(2) {
                let mid = (0.5 * (w[0].0 + w[1].0), 0.5 * (w[0].1 + w[1].1));
                let inside = |j: usize| {
                    let o = &scene.lanes[j];
                    j != i && distance_to(&o.centre, mid) < 0.5 * o.width + 0.05
                };
                let kind = if (0..i).any(inside) {
                    2
                } else if (i + 1..scene.lanes.len()).any(inside) {
                    1
                } else {
                    0
                };
                match runs.last_mut() {
                    Some((k, pts)) if *k == kind => pts.push(w[1]),
                    _ => runs.push((kind, vec![w[0], w[1]])),
                }
            }
            for (kind, pts) in runs {
                let parts = match kind {
                    0 => vec![pts],
                    1 => dashes(&pts, 3.0, 6.0),
                    _ => continue,
                };
                for p in parts {
                    out.push(Prim::Line {
                        pts: p.into_iter().map(px).collect(),
                        color: MARKING,
                        width: line_w,
                    });
                }
            }
        }
    }
    for m in &scene.landmarks {
        let (x, y) = px((m.x, m.y));
        let h = 2.2 * geo.scale;
        out.push(Prim::line((x, y - h), (x, y + h), LANDMARK, 2.0));
        out.push(Prim::text(
            (x + 4.0, y + h + 8.0),
            m.label.clone(),
            12.0,
            GREY_TEXT,
            Anchor::Left,
        ));
    }
    out
}

/// The four corners of a vehicle's rectangle in world coordinates.
pub fn corners(v: &Vehicle) -> [(f64, f64); 4] {
    let (s, c) = v.heading.sin_cos();
    let (hl, hw) = (0.5 * v.length, 0.5 * v.width);
    [(hl, hw), (hl, -hw), (-hl, -hw), (-hl, hw)]
        .map(|(dl, dw)| (v.x + dl * c - dw * s, v.y + dl * s + dw * c))
}

/// The fill colour of a vehicle.
pub(crate) fn vehicle_fill(v: &Vehicle) -> Rgb {
    if v.ego {
        EGO
    } else {
        v.estimate.map_or(NO_ESTIMATE, |e| c_color(e.mean))
    }
}

/// The vehicle nearest to the ego (by centre distance) and that distance.
pub(crate) fn nearest_to_ego(frame: &Frame) -> Option<(usize, usize, f64)> {
    let e = frame.vehicles.iter().position(|v| v.ego)?;
    let ego = &frame.vehicles[e];
    frame
        .vehicles
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != e)
        .map(|(i, v)| (i, (v.x - ego.x).hypot(v.y - ego.y)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, d)| (e, i, d))
}

/// A small text box: white background, text centred on `at`.
fn label_box(out: &mut Vec<Prim>, at: (f64, f64), text: String, size: f64, color: Rgb) {
    let w = text_width(&text, size) + 6.0;
    let h = size + 4.0;
    out.push(Prim::rect(
        at.0 - 0.5 * w,
        at.1 - 0.5 * h,
        at.0 + 0.5 * w,
        at.1 + 0.5 * h,
        PANEL,
    ));
    out.push(Prim::text(at, text, size, color, Anchor::Center));
}

/// The primitives of frame `i`.
pub(crate) fn frame_layers(scene: &Animation, geo: &Geometry, i: usize, speed: f64) -> FrameLayers {
    let f = &scene.frames[i];
    let cam = Geometry::camera_x(f);
    let px = |x: f64, y: f64| geo.road_pixel(cam, x, y);
    let mut road = Vec::new();

    // The ego-to-nearest line first, under the vehicles.
    let nearest = nearest_to_ego(f);
    if let Some((e, j, d)) = nearest {
        let (a, b) = (&f.vehicles[e], &f.vehicles[j]);
        let close = d < scene.d_safety;
        let (color, width) = if close { (ALERT, 3.0) } else { (LINE_OK, 1.5) };
        road.push(Prim::line(px(a.x, a.y), px(b.x, b.y), color, width));
    }
    for v in &f.vehicles {
        let pts: Vec<(f64, f64)> = corners(v).iter().map(|&(x, y)| px(x, y)).collect();
        let fill = vehicle_fill(v);
        road.push(Prim::Poly {
            pts: pts.clone(),
            fill,
        });
        let mut outline = pts.clone();
        outline.push(pts[0]);
        road.push(Prim::Line {
            pts: outline,
            color: OUTLINE,
            width: 1.0,
        });
        let ink = if fill.luminance() > 140.0 {
            INK
        } else {
            MARKING
        };
        road.push(Prim::bold(
            px(v.x, v.y),
            v.label.clone(),
            11.0,
            ink,
            Anchor::Center,
        ));
        if v.estimate.is_some() || v.c_true.is_some() {
            let top = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            let (cx, cy) = (px(v.x, v.y).0, top - 10.0);
            let (x0, x1) = (cx - 20.0, cx + 20.0);
            let at = |c: f64| x0 + (x1 - x0) * c.clamp(0.0, 1.0);
            road.push(Prim::rect(x0 - 1.0, cy - 4.0, x1 + 1.0, cy + 4.0, OUTLINE));
            road.push(Prim::rect(x0, cy - 3.0, x1, cy + 3.0, TRACK));
            let mut text = String::new();
            if let Some(e) = v.estimate {
                road.push(Prim::rect(
                    at(e.q05),
                    cy - 3.0,
                    at(e.q95).max(at(e.q05) + 1.0),
                    cy + 3.0,
                    BAND,
                ));
                road.push(Prim::rect(
                    at(e.mean) - 1.0,
                    cy - 6.0,
                    at(e.mean) + 1.0,
                    cy + 6.0,
                    INK,
                ));
                text = format!("ĉ {:.2}", e.mean);
            }
            if let Some(c) = v.c_true {
                road.push(Prim::rect(
                    at(c) - 1.0,
                    cy - 7.0,
                    at(c) + 1.0,
                    cy + 7.0,
                    ALERT,
                ));
                if text.is_empty() {
                    text = format!("c = {c}");
                }
            }
            road.push(Prim::text((x1 + 5.0, cy), text, 11.0, INK, Anchor::Left));
        }
    }
    if let Some((e, j, d)) = nearest {
        // On the line only where it is long enough to leave the vehicles' marks clear; the
        // header always has it.
        let (a, b) = (&f.vehicles[e], &f.vehicles[j]);
        let (pa, pb) = (px(a.x, a.y), px(b.x, b.y));
        if (pb.0 - pa.0).hypot(pb.1 - pa.1) > 130.0 {
            let color = if d < scene.d_safety { ALERT } else { INK };
            let mid = (0.5 * (pa.0 + pb.0), 0.5 * (pa.1 + pb.1) + 11.0);
            label_box(&mut road, mid, format!("{d:.1} m"), 11.0, color);
        }
    }
    if let (Some(cmd), Some(ego)) = (&f.command, f.vehicles.iter().find(|v| v.ego)) {
        // Under the ego (to its right), along its heading, forward for a positive value.
        let (s, c) = ego.heading.sin_cos();
        let off = 0.5 * ego.width + 1.3;
        let base = px(ego.x + off * s, ego.y - off * c);
        let dir = (c, -s);
        let max = scene.command_max.max(1e-9);
        let len = 34.0 * (cmd.value / max).clamp(-1.3, 1.3);
        let tip = (base.0 + dir.0 * len, base.1 + dir.1 * len);
        if len.abs() >= 4.0 {
            road.push(Prim::line(base, tip, ARROW, 2.5));
            let sg = len.signum();
            let (bx, by) = (tip.0 - dir.0 * 7.0 * sg, tip.1 - dir.1 * 7.0 * sg);
            let (nx, ny) = (-dir.1 * 4.0, dir.0 * 4.0);
            road.push(Prim::Poly {
                pts: vec![tip, (bx + nx, by + ny), (bx - nx, by - ny)],
                fill: ARROW,
            });
        } else {
            road.push(Prim::rect(
                base.0 - 2.0,
                base.1 - 2.0,
                base.0 + 2.0,
                base.1 + 2.0,
                ARROW,
            ));
        }
        // The value on a white box behind the arrow's tail, so lane lines never run
        // through it.
        let text = format!("{} {:+.2} {}", cmd.symbol, cmd.value, cmd.unit);
        let half = 0.5 * (text_width(&text, 11.0) + 6.0);
        let centre_x = if len >= 0.0 {
            base.0 - 4.0 - half
        } else {
            base.0 + 4.0 + half
        };
        label_box(&mut road, (centre_x, base.1), text, 11.0, ARROW);
    }

    let w = geo.width as f64;
    let mut header = vec![Prim::rect(0.0, 0.0, w, geo.header as f64, PANEL)];
    header.push(Prim::line(
        (0.0, geo.header as f64 - 0.5),
        (w, geo.header as f64 - 0.5),
        Rgb(200, 200, 200),
        1.0,
    ));
    header.push(Prim::bold(
        (12.0, 25.0),
        format!("t = {:.2} s", f.time),
        20.0,
        INK,
        Anchor::Left,
    ));
    let speed_text = if speed == 1.0 {
        "real time".to_string()
    } else {
        format!("{speed}x real time")
    };
    header.push(Prim::text(
        (150.0, 15.0),
        format!("{} · {speed_text}", scene.title),
        13.0,
        GREY_TEXT,
        Anchor::Left,
    ));
    let mut notes = f.notes.clone();
    for ev in &scene.events {
        if ev.time <= f.time + 1e-9 {
            notes.push(format!("{} at {:.2} s", ev.label, ev.time));
        }
    }
    header.push(Prim::text(
        (150.0, 35.0),
        notes.join(" · "),
        13.0,
        GREY_TEXT,
        Anchor::Left,
    ));
    if let Some(a) = &f.alert {
        header.push(Prim::bold(
            (w - 12.0, 15.0),
            a.clone(),
            14.0,
            ALERT,
            Anchor::Right,
        ));
    }
    if let Some((e, j, d)) = nearest {
        let close = d < scene.d_safety;
        let text = format!("{} to {}: {d:.1} m", f.vehicles[e].id, f.vehicles[j].id);
        let at = (w - 12.0, 35.0);
        header.push(if close {
            Prim::bold(at, text, 13.0, ALERT, Anchor::Right)
        } else {
            Prim::text(at, text, 13.0, INK, Anchor::Right)
        });
    }
    FrameLayers {
        header,
        road,
        shift: -cam * geo.scale,
    }
}

/// The legend under the road area (image coordinates).
pub(crate) fn footer_layer(scene: &Animation, geo: &Geometry) -> Vec<Prim> {
    let (w, h) = (geo.width as f64, geo.height as f64);
    let top = (geo.header + geo.road_height) as f64;
    let mut out = vec![
        Prim::rect(0.0, top, w, h, PANEL),
        Prim::line((0.0, top + 0.5), (w, top + 0.5), Rgb(200, 200, 200), 1.0),
    ];
    let size = 12.0;
    let (y1, y2) = (top + 19.0, top + 43.0);
    let mut x = 12.0;
    let item = |out: &mut Vec<Prim>, x: &mut f64, y: f64, text: String| {
        out.push(Prim::text(
            (*x, y),
            text.clone(),
            size,
            GREY_TEXT,
            Anchor::Left,
        ));
        *x += text_width(&text, size) + 18.0;
    };
    out.push(Prim::rect(x, y1 - 5.0, x + 20.0, y1 + 5.0, EGO));
    x += 26.0;
    item(&mut out, &mut x, y1, "ego".into());
    let steps = C_SHADES as usize;
    for k in 0..steps {
        let c = k as f64 / (steps - 1) as f64;
        let x0 = x + k as f64 * 5.0;
        out.push(Prim::rect(x0, y1 - 5.0, x0 + 5.0, y1 + 5.0, c_color(c)));
    }
    x += 5.0 * steps as f64 + 6.0;
    item(
        &mut out,
        &mut x,
        y1,
        "others by estimated cooperation ĉ: 0 never yields … 1 yields".into(),
    );
    out.push(Prim::rect(x, y1 - 5.0, x + 20.0, y1 + 5.0, NO_ESTIMATE));
    x += 26.0;
    item(&mut out, &mut x, y1, "no estimate".into());

    let mut x = 12.0;
    out.push(Prim::rect(x - 1.0, y2 - 4.0, x + 25.0, y2 + 4.0, OUTLINE));
    out.push(Prim::rect(x, y2 - 3.0, x + 24.0, y2 + 3.0, TRACK));
    out.push(Prim::rect(x + 8.0, y2 - 3.0, x + 18.0, y2 + 3.0, BAND));
    out.push(Prim::rect(x + 4.0, y2 - 7.0, x + 6.0, y2 + 7.0, ALERT));
    x += 31.0;
    item(
        &mut out,
        &mut x,
        y2,
        "90 % band of ĉ, red tick: true c".into(),
    );
    out.push(Prim::line((x, y2), (x + 22.0, y2), ALERT, 3.0));
    x += 28.0;
    item(
        &mut out,
        &mut x,
        y2,
        format!("ego to nearest, red under {} m", scene.d_safety),
    );
    out.push(Prim::line((x, y2), (x + 18.0, y2), ARROW, 2.5));
    out.push(Prim::Poly {
        pts: vec![(x + 24.0, y2), (x + 17.0, y2 - 4.0), (x + 17.0, y2 + 4.0)],
        fill: ARROW,
    });
    x += 30.0;
    item(&mut out, &mut x, y2, "planner's command".into());
    // Scale bar: 10 m, flush right.
    let bar = 10.0 * geo.scale;
    let x1 = w - 12.0;
    let x0 = x1 - bar;
    out.push(Prim::rect(x0, y2 - 2.0, x1, y2 + 2.0, INK));
    out.push(Prim::rect(x0, y2 - 6.0, x0 + 2.0, y2 + 6.0, INK));
    out.push(Prim::rect(x1 - 2.0, y2 - 6.0, x1, y2 + 6.0, INK));
    out.push(Prim::text(
        (x0 - 6.0, y2),
        "10 m",
        size,
        GREY_TEXT,
        Anchor::Right,
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dashes_alternate_on_and_off_along_the_line() {
        let d = dashes(&[(0.0, 0.0), (10.0, 0.0), (20.0, 0.0)], 3.0, 6.0);
        // On 0-3, off 3-9, on 9-12, off 12-18, on 18-20.
        let spans: Vec<(f64, f64)> = d.iter().map(|p| (p[0].0, p.last().unwrap().0)).collect();
        assert_eq!(spans.len(), 3);
        for ((a, b), (ea, eb)) in spans.iter().zip([(0.0, 3.0), (9.0, 12.0), (18.0, 20.0)]) {
            assert!((a - ea).abs() < 1e-9 && (b - eb).abs() < 1e-9, "{spans:?}");
        }
    }

    #[test]
    fn corners_are_the_rectangle_turned_to_the_heading() {
        let v = Vehicle {
            id: "a".into(),
            label: "A".into(),
            ego: false,
            x: 10.0,
            y: 5.0,
            heading: std::f64::consts::FRAC_PI_2,
            length: 4.0,
            width: 2.0,
            v: 0.0,
            a: 0.0,
            estimate: None,
            c_true: None,
            info: vec![],
        };
        // Pointing up (+y): the front corners are at y = 7, the sides at x = 9 and 11.
        let c = corners(&v);
        for (p, e) in c
            .iter()
            .zip([(9.0, 7.0), (11.0, 7.0), (11.0, 3.0), (9.0, 3.0)])
        {
            assert!(
                (p.0 - e.0).abs() < 1e-12 && (p.1 - e.1).abs() < 1e-12,
                "{c:?}"
            );
        }
    }

    #[test]
    fn distance_to_a_polyline_is_the_nearest_segment_distance() {
        let l = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)];
        assert!((distance_to(&l, (5.0, 3.0)) - 3.0).abs() < 1e-12);
        assert!((distance_to(&l, (13.0, 5.0)) - 3.0).abs() < 1e-12);
        assert!((distance_to(&l, (-3.0, -4.0)) - 5.0).abs() < 1e-12);
    }
}
