//! A small reader of plotters' SVG: the drawn polylines, rectangles, texts
//! and circles, and each chart's data → pixel map fitted to its own tick
//! labels.

use musculoplan::plot::palette::hex;

#[derive(Debug, Clone)]
pub struct Polyline {
    pub stroke: String,
    pub points: Vec<(f64, f64)>,
}

#[derive(Debug, Clone, Copy)]
pub struct Rect {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
}

impl Rect {
    /// Whether `p` lies inside with at least `margin` pixels to spare.
    pub fn contains(&self, p: (f64, f64), margin: f64) -> bool {
        p.0 >= self.x + margin
            && p.0 <= self.x + self.w - margin
            && p.1 >= self.y + margin
            && p.1 <= self.y + self.h - margin
    }
}

#[derive(Debug, Clone)]
pub struct Text {
    pub x: f64,
    pub y: f64,
    pub anchor: String,
    pub dy: String,
    pub content: String,
}

#[derive(Debug, Clone)]
pub struct Circle {
    pub cx: f64,
    pub cy: f64,
    pub fill: String,
}

pub struct Svg {
    pub width: f64,
    pub polylines: Vec<Polyline>,
    pub rects: Vec<(Rect, String)>,
    pub texts: Vec<Text>,
    pub circles: Vec<Circle>,
    pub elements: Vec<String>,
}

pub fn num(node: &roxmltree::Node, attr: &str) -> f64 {
    node.attribute(attr)
        .unwrap_or_else(|| panic!("<{}> without {attr}", node.tag_name().name()))
        .parse()
        .unwrap()
}

impl Svg {
    pub fn parse(text: &str) -> Svg {
        let doc = roxmltree::Document::parse(text).expect("well-formed XML");
        let root = doc.root_element();
        assert_eq!(root.tag_name().name(), "svg");
        assert_eq!(
            root.tag_name().namespace(),
            Some("http://www.w3.org/2000/svg")
        );
        let mut svg = Svg {
            width: num(&root, "width"),
            polylines: vec![],
            rects: vec![],
            texts: vec![],
            circles: vec![],
            elements: vec![],
        };
        for n in root.descendants().filter(|n| n.is_element()) {
            svg.elements.push(n.tag_name().name().to_string());
            // Nothing may point outside the document.
            for a in n.attributes() {
                assert!(
                    !a.name().contains("href"),
                    "{} has {}",
                    n.tag_name().name(),
                    a.name()
                );
                assert!(!a.value().contains("url("), "{}", a.value());
            }
            match n.tag_name().name() {
                "polyline" => svg.polylines.push(Polyline {
                    stroke: n.attribute("stroke").unwrap().to_string(),
                    points: n
                        .attribute("points")
                        .unwrap()
                        .split_whitespace()
                        .map(|p| {
                            let (x, y) = p.split_once(',').unwrap();
                            (x.parse().unwrap(), y.parse().unwrap())
                        })
                        .collect(),
                }),
                "rect" => svg.rects.push((
                    Rect {
                        x: num(&n, "x"),
                        y: num(&n, "y"),
                        w: num(&n, "width"),
                        h: num(&n, "height"),
                    },
                    n.attribute("fill").unwrap().to_string(),
                )),
                "circle" => svg.circles.push(Circle {
                    cx: num(&n, "cx"),
                    cy: num(&n, "cy"),
                    fill: n.attribute("fill").unwrap().to_string(),
                }),
                "text" => {
                    assert_eq!(n.attribute("font-family"), Some("sans-serif"));
                    svg.texts.push(Text {
                        x: num(&n, "x"),
                        y: num(&n, "y"),
                        anchor: n.attribute("text-anchor").unwrap().to_string(),
                        dy: n.attribute("dy").unwrap().to_string(),
                        content: n.text().unwrap_or("").trim().to_string(),
                    })
                }
                _ => {}
            }
        }
        svg
    }

    pub fn lines(&self, colour: (u8, u8, u8)) -> Vec<&Polyline> {
        self.polylines
            .iter()
            .filter(|p| p.stroke == hex(colour))
            .collect()
    }

    pub fn has_text(&self, needle: &str) -> bool {
        self.texts.iter().any(|t| t.content.contains(needle))
    }

    /// Bottom tick labels (centred under their tick), grouped by row.
    pub fn x_tick_rows(&self) -> Vec<Vec<(f64, f64, f64)>> {
        group(
            self.texts
                .iter()
                .filter(|t| t.anchor == "middle" && t.dy == "0.76em")
                .filter_map(|t| t.content.parse::<f64>().ok().map(|v| (t.y, t.x, v))),
        )
    }

    /// Left tick labels (right-aligned, vertically centred), grouped by column.
    pub fn y_tick_columns(&self) -> Vec<Vec<(f64, f64, f64)>> {
        group(
            self.texts
                .iter()
                .filter(|t| t.anchor == "end" && t.dy == "0.5ex")
                .filter_map(|t| t.content.parse::<f64>().ok().map(|v| (t.x, t.y, v))),
        )
    }
}

/// Groups `(key, pixel, value)` by equal key, sorted by key.
pub fn group(items: impl Iterator<Item = (f64, f64, f64)>) -> Vec<Vec<(f64, f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64, f64)>> = Vec::new();
    let mut items: Vec<_> = items.collect();
    items.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    for it in items {
        match out.last_mut() {
            Some(g) if g[0].0 == it.0 => g.push(it),
            _ => out.push(vec![it]),
        }
    }
    out
}

/// A linear data → pixel map fitted to tick labels (least squares); the
/// labels must sit on it to within pixel rounding.
#[derive(Debug, Clone, Copy)]
pub struct Axis {
    pub slope: f64,
    pub offset: f64,
}

impl Axis {
    pub fn fit(ticks: &[(f64, f64, f64)]) -> Axis {
        assert!(ticks.len() >= 3, "too few tick labels: {ticks:?}");
        let n = ticks.len() as f64;
        let (sv, sp) = ticks.iter().fold((0.0, 0.0), |a, t| (a.0 + t.2, a.1 + t.1));
        let (mv, mp) = (sv / n, sp / n);
        let (num, den) = ticks.iter().fold((0.0, 0.0), |a, t| {
            (a.0 + (t.2 - mv) * (t.1 - mp), a.1 + (t.2 - mv).powi(2))
        });
        let axis = Axis {
            slope: num / den,
            offset: mp - num / den * mv,
        };
        for t in ticks {
            assert!(
                (axis.px(t.2) - t.1).abs() < 1.0,
                "tick {} at {} px, fit {}",
                t.2,
                t.1,
                axis.px(t.2)
            );
        }
        axis
    }

    pub fn px(&self, v: f64) -> f64 {
        self.slope * v + self.offset
    }

    pub fn value(&self, px: f64) -> f64 {
        (px - self.offset) / self.slope
    }
}

#[derive(Debug, Clone, Copy)]
pub struct Chart {
    pub x: Axis,
    pub y: Axis,
}

impl Chart {
    pub fn px(&self, p: (f64, f64)) -> (f64, f64) {
        (self.x.px(p.0), self.y.px(p.1))
    }

    pub fn data(&self, p: (f64, f64)) -> (f64, f64) {
        (self.x.value(p.0), self.y.value(p.1))
    }
}

pub fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
}

pub fn segment_distance(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, (a.0 + t * dx, a.1 + t * dy))
}

pub fn distance_to(p: (f64, f64), line: &[(f64, f64)]) -> f64 {
    if line.len() == 1 {
        return dist(p, line[0]);
    }
    line.windows(2)
        .map(|w| segment_distance(p, w[0], w[1]))
        .fold(f64::INFINITY, f64::min)
}

/// plotters floors pixel coordinates (< 1 px per axis; the tick-label fit
/// absorbs half of it), plus the renderer's 0.3 px simplification.
pub const TOL_PX: f64 = 1.5;

/// Every data point, mapped, lies on the drawn line; and the line starts and
/// ends where the data does.
pub fn assert_traces(chart: &Chart, line: &Polyline, data: &[(f64, f64)], what: &str) {
    assert!(
        line.points.len() >= 2,
        "{what}: {} points",
        line.points.len()
    );
    assert!(line.points.len() <= data.len());
    for (i, &p) in data.iter().enumerate() {
        let d = distance_to(chart.px(p), &line.points);
        assert!(
            d <= TOL_PX,
            "{what}: sample {i} {p:?} is {d:.2} px from the drawn line"
        );
    }
    assert!(
        dist(line.points[0], chart.px(data[0])) <= TOL_PX,
        "{what}: first point"
    );
    assert!(
        dist(
            *line.points.last().unwrap(),
            chart.px(*data.last().unwrap())
        ) <= TOL_PX,
        "{what}: last point"
    );
}
