//! Reading back what a plot drew, from its SVG: the elements plotters writes, with their
//! pixel coordinates, so that a test can check where a mark sits against the axes.

/// The value of attribute `name` in an element's text.
pub fn attr<'a>(el: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let start = el.find(&key)? + key.len();
    Some(&el[start..start + el[start..].find('"')?])
}

/// The number of attribute `name` of an element.
fn num(el: &str, name: &str) -> f64 {
    attr(el, name)
        .unwrap_or_else(|| panic!("no {name} in {el}"))
        .parse()
        .unwrap()
}

/// The opening tags of every `<name ...>` element of `svg`.
fn elements<'a>(svg: &'a str, name: &str) -> Vec<&'a str> {
    svg.split(&format!("<{name}"))
        .skip(1)
        .filter(|el| el.starts_with(' '))
        .map(|el| &el[..el.find('>').unwrap()])
        .collect()
}

/// The points of a `points` attribute.
fn points(el: &str) -> Vec<(f64, f64)> {
    attr(el, "points")
        .unwrap()
        .split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect()
}

/// The polylines of an SVG drawn in `stroke` (e.g. `#9467BD`), as pixel points.
pub fn polylines(svg: &str, stroke: &str) -> Vec<Vec<(f64, f64)>> {
    elements(svg, "polyline")
        .into_iter()
        .filter(|el| attr(el, "stroke").is_some_and(|c| c.eq_ignore_ascii_case(stroke)))
        .map(points)
        .collect()
}

/// The polylines of an SVG drawn in `stroke` with stroke width `width`.
pub fn polylines_of_width(svg: &str, stroke: &str, width: &str) -> Vec<Vec<(f64, f64)>> {
    elements(svg, "polyline")
        .into_iter()
        .filter(|el| {
            attr(el, "stroke").is_some_and(|c| c.eq_ignore_ascii_case(stroke))
                && attr(el, "stroke-width") == Some(width)
        })
        .map(points)
        .collect()
}

/// One `<text>`: its anchor point, font size, anchor (`start`, `middle`, `end`) and text.
#[derive(Clone, Debug, PartialEq)]
pub struct Text {
    pub x: f64,
    pub y: f64,
    pub size: f64,
    pub anchor: String,
    pub text: String,
}

/// Every `<text>` of `svg`, in drawing order.
pub fn texts(svg: &str) -> Vec<Text> {
    svg.split("<text")
        .skip(1)
        .map(|el| {
            let open = &el[..el.find('>').unwrap()];
            let body = &el[open.len() + 1..el.find("</text>").unwrap()];
            let body = body
                .trim()
                .replace("&apos;", "'")
                .replace("&quot;", "\"")
                .replace("&lt;", "<")
                .replace("&gt;", ">")
                .replace("&amp;", "&");
            Text {
                x: num(open, "x"),
                y: num(open, "y"),
                size: num(open, "font-size"),
                anchor: attr(open, "text-anchor").unwrap_or("start").to_string(),
                text: body,
            }
        })
        .collect()
}

/// The y of every `<text>` whose content is `text`.
pub fn text_ys(svg: &str, text: &str) -> Vec<f64> {
    texts(svg)
        .into_iter()
        .filter(|t| t.text == text)
        .map(|t| t.y)
        .collect()
}

/// One filled `<circle>`: centre, radius, fill.
#[derive(Clone, Debug, PartialEq)]
pub struct Circle {
    pub x: f64,
    pub y: f64,
    pub r: f64,
    pub fill: String,
}

/// Every filled `<circle>` of `svg`.
pub fn circles(svg: &str) -> Vec<Circle> {
    elements(svg, "circle")
        .into_iter()
        .filter_map(|el| {
            let fill = attr(el, "fill")?;
            (fill != "none").then(|| Circle {
                x: num(el, "cx"),
                y: num(el, "cy"),
                r: num(el, "r"),
                fill: fill.to_ascii_uppercase(),
            })
        })
        .collect()
}

/// One filled `<rect>`: left, top, width, height and fill.
#[derive(Clone, Debug, PartialEq)]
pub struct Rect {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
    pub fill: String,
}

/// Every `<rect>` of `svg` filled with `fill`, in drawing order.
pub fn rects(svg: &str, fill: &str) -> Vec<Rect> {
    elements(svg, "rect")
        .into_iter()
        .filter(|el| attr(el, "fill").is_some_and(|f| f.eq_ignore_ascii_case(fill)))
        .map(|el| Rect {
            x: num(el, "x"),
            y: num(el, "y"),
            w: num(el, "width"),
            h: num(el, "height"),
            fill: fill.to_ascii_uppercase(),
        })
        .collect()
}

/// The colour of an RGB triple as plotters writes it in an SVG (`#1F77B4`).
pub fn hex(c: plotters::style::RGBColor) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

/// How often `svg` writes the trailing driver's c as c with a subscript T: a `<text>` "T"
/// smaller than the text before it, which ends in "c", and lower than it. Every literal
/// `c_T` fails the check.
pub fn subscript_ts(svg: &str) -> usize {
    assert!(!svg.contains("c_T"), "a literal c_T in the picture");
    let t = texts(svg);
    t.windows(2)
        .filter(|w| {
            w[1].text == "T"
                && w[0].text.ends_with('c')
                && w[1].size < w[0].size * 0.8
                && w[1].y > w[0].y + 2.0
                && w[1].x > w[0].x
        })
        .count()
}
