//! Small inline-SVG plots for the HTML report: axes with round ticks, histograms, scatter and
//! line series. Only presentation: the numbers come from the report; non-finite values are
//! left out (a NaN coordinate would make the browser drop the whole shape), and every text is
//! escaped (plane and parameter names come from user files).

use std::fmt::Write as _;

/// Width and height of every plot, in CSS pixels (two fit side by side on a printed page).
const WIDTH: f64 = 440.0;
const HEIGHT: f64 = 250.0;
/// Margins: left and bottom hold the tick labels and axis titles, top the title and legend.
const LEFT: f64 = 58.0;
const RIGHT: f64 = 12.0;
const TOP: f64 = 34.0;
const BOTTOM: f64 = 40.0;
/// Ticks aimed at per axis (the round step chosen gives 3 to 8).
const TICKS: usize = 5;

/// Colours of the report (colour-blind safe pair, grey for "before").
pub(crate) const BEFORE: &str = "#9a9a9a";
/// Colour of the calibrated ("after") series.
pub(crate) const AFTER: &str = "#1f5fa8";
/// Colour of marked (outlier) points.
pub(crate) const MARKED: &str = "#c0392b";

/// Text safe inside HTML/SVG element content and attribute values.
pub(crate) fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Mark {
    /// Small filled dots.
    Dots,
    /// Open rings, larger: points to look at (outliers, dropped touches).
    Rings,
    /// A polyline with dots.
    Line,
}

/// One series of `(x, y)` points.
#[derive(Clone, Debug)]
pub(crate) struct Series {
    /// Legend text.
    pub label: String,
    /// The points; non-finite ones are skipped.
    pub points: Vec<(f64, f64)>,
    /// CSS colour.
    pub color: &'static str,
    /// Drawing style.
    pub mark: Mark,
}

/// A plot's titles and axis scales.
#[derive(Clone, Debug)]
pub(crate) struct Frame {
    /// Title above the plot.
    pub title: String,
    /// Title of the horizontal axis.
    pub x_label: String,
    /// Title of the vertical axis.
    pub y_label: String,
    /// Logarithmic vertical axis (non-positive values are skipped).
    pub log_y: bool,
    /// A horizontal reference line `(y, label)` (e.g. the rank tolerance).
    pub reference: Option<(f64, String)>,
}

/// Linear map of a data interval onto a pixel interval.
#[derive(Clone, Copy)]
struct Scale {
    lo: f64,
    hi: f64,
    from: f64,
    to: f64,
    log: bool,
}

impl Scale {
    fn at(&self, v: f64) -> f64 {
        let v = if self.log { v.log10() } else { v };
        self.from + (v - self.lo) / (self.hi - self.lo) * (self.to - self.from)
    }
}

/// `[lo, hi]` widened to a non-empty interval.
fn span(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        (lo, hi)
    } else {
        let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        (lo - pad, hi + pad)
    }
}

/// Round tick positions covering `[lo, hi]` (steps 1, 2 or 5 × 10^k).
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let raw = (hi - lo) / TICKS as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|s| *s >= raw).unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|i| i as f64 * step).collect()
}

/// A tick label: few digits, no "-0".
fn tick_text(v: f64) -> String {
    let a = v.abs();
    let s = if a == 0.0 {
        "0".to_string()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.0e}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    if s == "-0" { "0".into() } else { s }
}

fn open(out: &mut String, title: &str) {
    let _ = write!(
        out,
        r#"<svg class="plot" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" role="img"><title>{t}</title><text x="{LEFT}" y="14" class="ptitle">{t}</text>"#,
        t = escape(title)
    );
}

fn empty(title: &str) -> String {
    let mut out = String::new();
    open(&mut out, title);
    let _ = write!(
        out,
        r#"<text x="{}" y="{}" class="empty" text-anchor="middle">no data</text></svg>"#,
        WIDTH / 2.0,
        HEIGHT / 2.0
    );
    out
}

/// Axes, ticks, grid and axis titles; returns the two scales.
fn axes(out: &mut String, frame: &Frame, x: (f64, f64), y: (f64, f64)) -> (Scale, Scale) {
    let (x0, x1) = span(x.0, x.1);
    let (y0, y1) = if frame.log_y {
        (y.0.log10().floor(), y.1.log10().ceil().max(y.0.log10().floor() + 1.0))
    } else {
        span(y.0, y.1)
    };
    let sx = Scale { lo: x0, hi: x1, from: LEFT, to: WIDTH - RIGHT, log: false };
    let sy = Scale { lo: y0, hi: y1, from: HEIGHT - BOTTOM, to: TOP, log: frame.log_y };
    let _ = write!(
        out,
        r#"<rect x="{LEFT}" y="{TOP}" width="{}" height="{}" class="frame"/>"#,
        WIDTH - LEFT - RIGHT,
        HEIGHT - TOP - BOTTOM
    );
    for t in ticks(x0, x1) {
        let px = sx.at(t);
        let _ = write!(
            out,
            r#"<line x1="{px:.1}" y1="{TOP}" x2="{px:.1}" y2="{}" class="grid"/><text x="{px:.1}" y="{}" class="tick" text-anchor="middle">{}</text>"#,
            HEIGHT - BOTTOM,
            HEIGHT - BOTTOM + 13.0,
            tick_text(t)
        );
    }
    let y_ticks: Vec<(f64, String)> = if frame.log_y {
        let step = ((y1 - y0) / TICKS as f64).ceil().max(1.0);
        let mut e = y0;
        let mut v = vec![];
        while e <= y1 + 1e-9 {
            v.push((10f64.powf(e), format!("1e{e:.0}")));
            e += step;
        }
        v
    } else {
        ticks(y0, y1).into_iter().map(|t| (t, tick_text(t))).collect()
    };
    for (t, label) in y_ticks {
        let py = sy.at(t);
        let _ = write!(
            out,
            r#"<line x1="{LEFT}" y1="{py:.1}" x2="{}" y2="{py:.1}" class="grid"/><text x="{}" y="{:.1}" class="tick" text-anchor="end">{label}</text>"#,
            WIDTH - RIGHT,
            LEFT - 4.0,
            py + 3.5
        );
    }
    let _ = write!(
        out,
        r#"<text x="{:.1}" y="{}" class="axis" text-anchor="middle">{}</text><text transform="translate(13 {:.1}) rotate(-90)" class="axis" text-anchor="middle">{}</text>"#,
        (LEFT + WIDTH - RIGHT) / 2.0,
        HEIGHT - 6.0,
        escape(&frame.x_label),
        (TOP + HEIGHT - BOTTOM) / 2.0,
        escape(&frame.y_label)
    );
    if let Some((v, label)) = frame.reference.as_ref().filter(|(v, _)| v.is_finite() && (!frame.log_y || *v > 0.0)) {
        let py = sy.at(*v).clamp(TOP, HEIGHT - BOTTOM);
        let _ = write!(
            out,
            r#"<line x1="{LEFT}" y1="{py:.1}" x2="{}" y2="{py:.1}" class="ref"/><text x="{}" y="{:.1}" class="tick" text-anchor="end">{}</text>"#,
            WIDTH - RIGHT,
            WIDTH - RIGHT - 3.0,
            py - 3.0,
            escape(label)
        );
    }
    (sx, sy)
}

fn legend(out: &mut String, entries: &[(&str, &str)]) {
    let mut x = WIDTH - RIGHT;
    for (label, color) in entries.iter().rev() {
        let w = 8.0 + 6.0 * label.chars().count() as f64;
        x -= w + 10.0;
        let _ = write!(
            out,
            r#"<rect x="{x:.1}" y="21" width="8" height="8" fill="{color}"/><text x="{:.1}" y="29" class="tick">{}</text>"#,
            x + 11.0,
            escape(label)
        );
    }
}

/// Finite points of `s` (positive `y` on a log axis).
fn usable(s: &Series, log_y: bool) -> impl Iterator<Item = (f64, f64)> + '_ {
    s.points.iter().copied().filter(move |(x, y)| x.is_finite() && y.is_finite() && (!log_y || *y > 0.0))
}

/// A scatter/line plot of `series` ("no data" when none has a usable point).
pub(crate) fn scatter(frame: &Frame, series: &[Series]) -> String {
    let all: Vec<(f64, f64)> = series.iter().flat_map(|s| usable(s, frame.log_y)).collect();
    if all.is_empty() {
        return empty(&frame.title);
    }
    let fold = |f: fn(&(f64, f64)) -> f64| {
        all.iter().map(f).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
    };
    let x = fold(|p| p.0);
    let mut y = fold(|p| p.1);
    if !frame.log_y {
        y = (y.0.min(0.0), y.1.max(0.0));
    }
    let mut out = String::new();
    open(&mut out, &frame.title);
    let (sx, sy) = axes(&mut out, frame, x, y);
    for s in series {
        let pts: Vec<(f64, f64)> = usable(s, frame.log_y).map(|(a, b)| (sx.at(a), sy.at(b))).collect();
        if s.mark == Mark::Line && pts.len() > 1 {
            let path: Vec<String> = pts.iter().map(|(a, b)| format!("{a:.1},{b:.1}")).collect();
            let _ = write!(
                out,
                r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="1.5"/>"#,
                path.join(" "),
                s.color
            );
        }
        for (a, b) in pts {
            let _ = match s.mark {
                Mark::Rings => write!(
                    out,
                    r#"<circle cx="{a:.1}" cy="{b:.1}" r="4" fill="none" stroke="{}" stroke-width="1.5"/>"#,
                    s.color
                ),
                _ => write!(out, r#"<circle cx="{a:.1}" cy="{b:.1}" r="2" fill="{}"/>"#, s.color),
            };
        }
    }
    let entries: Vec<(&str, &str)> =
        series.iter().filter(|s| !s.label.is_empty()).map(|s| (s.label.as_str(), s.color)).collect();
    legend(&mut out, &entries);
    out.push_str("</svg>");
    out
}

/// Bins of a histogram.
const BINS: usize = 24;
/// Smallest top of a histogram's count axis: with [`TICKS`] ticks, steps of 1 or more.
const MIN_COUNT_AXIS: usize = 5;

/// Overlaid histograms of `series` (label, values, colour) on common bins.
pub(crate) fn histogram(frame: &Frame, series: &[(&str, &[f64], &'static str)]) -> String {
    let finite = || series.iter().flat_map(|(_, v, _)| v.iter().copied().filter(|x| x.is_finite()));
    let (lo, hi) = finite().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return empty(&frame.title);
    }
    let (lo, hi) = span(lo, hi);
    let width = (hi - lo) / BINS as f64;
    let counts: Vec<Vec<usize>> = series
        .iter()
        .map(|(_, v, _)| {
            let mut c = vec![0; BINS];
            for x in v.iter().filter(|x| x.is_finite()) {
                c[(((x - lo) / width) as usize).min(BINS - 1)] += 1;
            }
            c
        })
        .collect();
    // At least MIN_COUNT_AXIS so that the count ticks are whole numbers.
    let top = counts.iter().flatten().copied().max().unwrap_or(0).max(MIN_COUNT_AXIS) as f64;
    let mut out = String::new();
    open(&mut out, &frame.title);
    let (sx, sy) = axes(&mut out, frame, (lo, hi), (0.0, top));
    for ((_, _, color), c) in series.iter().zip(&counts) {
        for (i, &n) in c.iter().enumerate().filter(|(_, n)| **n > 0) {
            let (x0, x1) = (sx.at(lo + i as f64 * width), sx.at(lo + (i + 1) as f64 * width));
            let (y0, y1) = (sy.at(0.0), sy.at(n as f64));
            let _ = write!(
                out,
                r#"<rect x="{x0:.1}" y="{y1:.1}" width="{:.1}" height="{:.1}" fill="{color}" fill-opacity="0.55"/>"#,
                (x1 - x0).max(0.5),
                y0 - y1
            );
        }
    }
    let entries: Vec<(&str, &str)> = series.iter().map(|(l, _, c)| (*l, *c)).collect();
    legend(&mut out, &entries);
    out.push_str("</svg>");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(title: &str, log_y: bool) -> Frame {
        Frame {
            title: title.into(),
            x_label: "x <m>".into(),
            y_label: "y & z".into(),
            log_y,
            reference: Some((1e-3, "tol".into())),
        }
    }

    #[test]
    fn escapes_markup_in_every_text() {
        assert_eq!(escape(r#"<b a="1">&'"#), "&lt;b a=&quot;1&quot;&gt;&amp;&#39;");
        let s =
            Series { label: "<script>".into(), points: vec![(0.0, 1.0), (1.0, 2.0)], color: AFTER, mark: Mark::Line };
        let svg = scatter(&frame("plane </svg><script>", false), &[s]);
        assert!(!svg.contains("<script>") && svg.contains("&lt;script&gt;"), "{svg}");
        assert!(svg.contains("x &lt;m&gt;") && svg.contains("y &amp; z"));
    }

    #[test]
    fn empty_and_non_finite_data_say_no_data() {
        let nan = Series {
            label: "a".into(),
            points: vec![(f64::NAN, 1.0), (0.0, f64::INFINITY)],
            color: AFTER,
            mark: Mark::Dots,
        };
        for svg in [
            scatter(&frame("t", false), &[]),
            scatter(&frame("t", false), &[nan]),
            histogram(&frame("h", false), &[("a", &[], AFTER)]),
        ] {
            assert!(svg.contains("no data") && svg.starts_with("<svg") && svg.ends_with("</svg>"), "{svg}");
        }
        let log = Series { label: "a".into(), points: vec![(0.0, 0.0), (1.0, -1.0)], color: AFTER, mark: Mark::Dots };
        assert!(scatter(&frame("t", true), &[log]).contains("no data"));
    }

    #[test]
    fn output_is_nan_free_with_mixed_and_degenerate_data() {
        let values = [0.0, f64::NAN, 1e-4, -2e-4, f64::INFINITY];
        let same = [0.5; 7];
        let svgs = [
            histogram(&frame("h", false), &[("before", &values, BEFORE), ("after", &same, AFTER)]),
            histogram(&frame("one", false), &[("a", &[3.0], AFTER)]),
            scatter(
                &frame("s", true),
                &[Series {
                    label: "σ".into(),
                    points: vec![(1.0, 10.0), (2.0, 1e-12), (3.0, f64::NAN)],
                    color: AFTER,
                    mark: Mark::Line,
                }],
            ),
            scatter(
                &frame("flat", false),
                &[Series { label: String::new(), points: vec![(1.0, 0.0); 3], color: MARKED, mark: Mark::Rings }],
            ),
        ];
        for svg in svgs {
            assert!(!svg.contains("NaN") && !svg.contains("inf"), "{svg}");
            assert_eq!(svg.matches("<svg").count(), svg.matches("</svg>").count());
        }
    }

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        let t = ticks(0.0, 1.0);
        assert_eq!(t.first(), Some(&0.0));
        assert!((t[1] - 0.2).abs() < 1e-12 && t.len() == 6, "{t:?}");
        assert_eq!(tick_text(-0.0), "0");
        assert_eq!(tick_text(0.25), "0.25");
        assert_eq!(tick_text(1e-6), "1e-6");
    }
}
