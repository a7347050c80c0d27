//! The animated GIF: each frame's display list drawn with plotters into an RGB buffer, then
//! mapped onto one global palette (every colour the view uses exactly, a colour cube for the
//! blends of anti-aliased text) and LZW-encoded by the `gif` crate.

use super::layout::{
    self, Anchor, BACKGROUND, FrameLayers, Geometry, Prim, Rgb, footer_layer, frame_layers,
    road_layer,
};
use super::{Animation, ReplayError, ReplayOptions, register_fonts};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::borrow::Cow;
use std::collections::HashMap;
use std::path::Path;

/// The ego's colour in the replay (exact in the GIF's palette).
pub const EGO_COLOR: Rgb = layout::EGO;
/// The road surface's colour in the replay (exact in the GIF's palette).
pub const ROAD_COLOR: Rgb = layout::ASPHALT;
/// The colour around the road (exact in the GIF's palette).
pub const OFF_ROAD_COLOR: Rgb = layout::BACKGROUND;

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

fn ipt(p: (f64, f64), dx: f64) -> (i32, i32) {
    ((p.0 + dx).round() as i32, p.1.round() as i32)
}

/// Draws `prims` shifted by `dx` px; primitives entirely outside the area are skipped.
fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    prims: &[Prim],
    dx: f64,
) -> Result<(), String> {
    let w = area.dim_in_pixel().0 as f64;
    let visible = |pts: &[(f64, f64)]| {
        let (lo, hi) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                (l.min(p.0 + dx), h.max(p.0 + dx))
            });
        hi >= -20.0 && lo <= w + 20.0
    };
    for p in prims {
        match p {
            Prim::Poly { pts, fill } => {
                if visible(pts) {
                    let pts: Vec<(i32, i32)> = pts.iter().map(|&q| ipt(q, dx)).collect();
                    area.draw(&Polygon::new(pts, rgb(*fill).filled()))
                        .map_err(|e| e.to_string())?;
                }
            }
            Prim::Line { pts, color, width } => {
                if visible(pts) {
                    let pts: Vec<(i32, i32)> = pts.iter().map(|&q| ipt(q, dx)).collect();
                    let style = rgb(*color).stroke_width(width.round().max(1.0) as u32);
                    area.draw(&PathElement::new(pts, style))
                        .map_err(|e| e.to_string())?;
                }
            }
            Prim::Text {
                at,
                text,
                size,
                color,
                anchor,
                bold,
            } => {
                if text.is_empty() || !visible(&[*at]) && !visible(&[(at.0 + 200.0, at.1)]) {
                    continue;
                }
                let h = match anchor {
                    Anchor::Left => HPos::Left,
                    Anchor::Center => HPos::Center,
                    Anchor::Right => HPos::Right,
                };
                let style = if *bold {
                    FontStyle::Bold
                } else {
                    FontStyle::Normal
                };
                let font = ("sans-serif", *size, style)
                    .into_font()
                    .color(&rgb(*color))
                    .pos(Pos::new(h, VPos::Center));
                area.draw(&Text::new(text.as_str(), ipt(*at, dx), font))
                    .map_err(|e| e.to_string())?;
            }
        }
    }
    Ok(())
}

/// Draws frame `layers` into `root` (`geo.width` x `geo.height`).
fn draw_frame<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    geo: &Geometry,
    road: &[Prim],
    footer: &[Prim],
    layers: &FrameLayers,
) -> Result<(), String> {
    root.fill(&rgb(BACKGROUND)).map_err(|e| e.to_string())?;
    let road_area = root
        .clone()
        .shrink((0, geo.header), (geo.width, geo.road_height));
    draw(&road_area, road, layers.shift)?;
    draw(&road_area, &layers.road, 0.0)?;
    draw(&root, &layers.header, 0.0)?;
    draw(&root, footer, 0.0)?;
    root.present().map_err(|e| e.to_string())
}

/// The global palette: the exact colours first, then a 6 x 6 x 6 cube.
struct Palette {
    bytes: Vec<u8>,
    exact: HashMap<Rgb, u8>,
    /// Nearest entry per 5-bit-per-channel cell, for blended pixels.
    lut: Vec<u8>,
}

impl Palette {
    fn new(colors: &[Rgb]) -> Palette {
        let mut entries: Vec<Rgb> = Vec::with_capacity(256);
        let mut exact = HashMap::new();
        for &c in colors {
            if entries.len() < 40 && !exact.contains_key(&c) {
                exact.insert(c, entries.len() as u8);
                entries.push(c);
            }
        }
        let level = |i: u32| (i * 51) as u8;
        for r in 0..6 {
            for g in 0..6 {
                for b in 0..6 {
                    if entries.len() < 256 {
                        entries.push(Rgb(level(r), level(g), level(b)));
                    }
                }
            }
        }
        let mut lut = vec![0u8; 1 << 15];
        for (cell, slot) in lut.iter_mut().enumerate() {
            let centre = |shift: usize| (((cell >> shift) & 31) * 8 + 4) as i32;
            let (r, g, b) = (centre(10), centre(5), centre(0));
            let mut best = (i32::MAX, 0u8);
            for (i, e) in entries.iter().enumerate() {
                let d = (e.0 as i32 - r).pow(2) + (e.1 as i32 - g).pow(2) + (e.2 as i32 - b).pow(2);
                if d < best.0 {
                    best = (d, i as u8);
                }
            }
            *slot = best.1;
        }
        let bytes = entries.iter().flat_map(|c| [c.0, c.1, c.2]).collect();
        Palette { bytes, exact, lut }
    }

    fn index(&self, buf: &[u8], out: &mut Vec<u8>) {
        out.clear();
        let mut last: Option<(Rgb, u8)> = None;
        for px in buf.chunks_exact(3) {
            let c = Rgb(px[0], px[1], px[2]);
            let i = match last {
                Some((lc, li)) if lc == c => li,
                _ => {
                    let i = self.exact.get(&c).copied().unwrap_or_else(|| {
                        let cell = ((c.0 as usize >> 3) << 10)
                            | ((c.1 as usize >> 3) << 5)
                            | (c.2 as usize >> 3);
                        self.lut[cell]
                    });
                    last = Some((c, i));
                    i
                }
            };
            out.push(i);
        }
    }
}

/// The frame delays in 1/100 s of the frames at `times`, shown at `speed` times real time:
/// rounded on the running total so that the whole replay keeps real time; the last frame
/// lasts as long as the step before it (or `last` when there is one frame).
pub(crate) fn delays_cs(times: &[f64], speed: f64, last: f64) -> Vec<u16> {
    let t0 = times.first().copied().unwrap_or(0.0);
    let mark = |t: f64| ((t - t0) / speed * 100.0).round() as i64;
    let mut out = Vec::with_capacity(times.len());
    for k in 0..times.len() {
        let end = match times.get(k + 1) {
            Some(&t) => t,
            None if k > 0 => times[k] + (times[k] - times[k - 1]),
            None => times[k] + last,
        };
        let d = (mark(end) - mark(times[k])).clamp(2, u16::MAX as i64);
        out.push(d as u16);
    }
    out
}

/// The replay of `scene` as an animated GIF (looping): one frame per drawn scene frame
/// ([`ReplayOptions::frame_indices`]), at real time divided by `opts.speed`.
pub fn gif_bytes(scene: &Animation, opts: &ReplayOptions) -> Result<Vec<u8>, ReplayError> {
    opts.validate()?;
    scene.validate()?;
    register_fonts()?;
    let geo = Geometry::of(scene, opts);
    let road = road_layer(scene, &geo);
    let footer = footer_layer(scene, &geo);
    let picked = opts.frame_indices(scene.frames.len(), scene.frame_dt);
    let layers: Vec<FrameLayers> = picked
        .iter()
        .map(|&i| frame_layers(scene, &geo, i, opts.speed))
        .collect();

    let mut colors = vec![BACKGROUND, EGO_COLOR];
    colors.extend(
        (0..layout::C_SHADES).map(|k| layout::c_color(k as f64 / (layout::C_SHADES - 1) as f64)),
    );
    for p in road
        .iter()
        .chain(&footer)
        .chain(layers.iter().flat_map(|l| l.header.iter().chain(&l.road)))
    {
        colors.push(p.color());
    }
    let palette = Palette::new(&colors);

    let (w, h) = (geo.width as u16, geo.height as u16);
    let mut out = Vec::new();
    {
        let enc_err = |e: gif::EncodingError| ReplayError::Encode(e.to_string());
        let mut enc = gif::Encoder::new(&mut out, w, h, &palette.bytes).map_err(enc_err)?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(enc_err)?;
        let times: Vec<f64> = picked.iter().map(|&i| scene.frames[i].time).collect();
        let delays = delays_cs(&times, opts.speed, scene.frame_dt / opts.speed);
        let mut buf = vec![0u8; geo.width as usize * geo.height as usize * 3];
        let mut idx = Vec::with_capacity(buf.len() / 3);
        for (l, delay) in layers.iter().zip(delays) {
            let root = BitMapBackend::with_buffer(&mut buf, (geo.width, geo.height));
            draw_frame(root.into_drawing_area(), &geo, &road, &footer, l)
                .map_err(ReplayError::Encode)?;
            palette.index(&buf, &mut idx);
            let frame = gif::Frame {
                width: w,
                height: h,
                delay,
                buffer: Cow::Borrowed(&idx),
                ..gif::Frame::default()
            };
            enc.write_frame(&frame).map_err(enc_err)?;
        }
    }
    Ok(out)
}

/// One frame of the replay as an RGB image (`width`, `height`, pixels), for a still such as
/// the README's.
pub fn frame_rgb(
    scene: &Animation,
    opts: &ReplayOptions,
    index: usize,
) -> Result<(u32, u32, Vec<u8>), ReplayError> {
    opts.validate()?;
    scene.validate()?;
    if index >= scene.frames.len() {
        return Err(ReplayError::Animation(format!(
            "frame {index} does not exist ({} frames)",
            scene.frames.len()
        )));
    }
    register_fonts()?;
    let geo = Geometry::of(scene, opts);
    let road = road_layer(scene, &geo);
    let footer = footer_layer(scene, &geo);
    let layers = frame_layers(scene, &geo, index, opts.speed);
    let mut buf = vec![0u8; geo.width as usize * geo.height as usize * 3];
    let root = BitMapBackend::with_buffer(&mut buf, (geo.width, geo.height));
    draw_frame(root.into_drawing_area(), &geo, &road, &footer, &layers)
        .map_err(ReplayError::Encode)?;
    Ok((geo.width, geo.height, buf))
}

/// Writes an RGB image (`width` x `height`, e.g. from [`frame_rgb`]) as a PNG file.
pub fn write_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), ReplayError> {
    let err = |e: String| ReplayError::Encode(format!("{}: {e}", path.display()));
    let mut root = BitMapBackend::new(path, (width, height));
    root.blit_bitmap((0, 0), (width, height), rgb)
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_keep_real_time_on_the_running_total() {
        // 0.2 s frames at speed 3: 6.67 cs each; rounded on the total 7, 6, 7, ...
        let times: Vec<f64> = (0..7).map(|i| 0.2 * i as f64).collect();
        let d = delays_cs(&times, 3.0, 0.2 / 3.0);
        assert_eq!(d, [7, 6, 7, 7, 6, 7, 7]);
        let total: u32 = d[..6].iter().map(|&x| x as u32).sum();
        assert_eq!(total, 40); // 1.2 s / 3 = 40 cs
        assert_eq!(delays_cs(&[0.0], 1.0, 0.2), [20]);
    }

    #[test]
    fn palette_keeps_exact_colours_and_maps_blends_to_the_nearest() {
        let p = Palette::new(&[Rgb(31, 119, 180), Rgb(236, 238, 232)]);
        let mut idx = Vec::new();
        p.index(&[31, 119, 180, 236, 238, 232, 250, 2, 3], &mut idx);
        assert_eq!(&idx[..2], &[0, 1]);
        let k = idx[2] as usize * 3;
        // Nearest cube colour to (250, 2, 3) is pure red.
        assert_eq!(&p.bytes[k..k + 3], &[255, 0, 0]);
    }
}
