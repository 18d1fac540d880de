//! A hand-written SVG figure of one scenario run (drone 0), laid out like the paper's plots:
//! stacked panels sharing the time axis, events drawn as vertical lines.
//!
//! Panels, top to bottom: x, y, z (true position, desired position `p_d`, raw setpoint), the
//! external-force estimate `f̂_e` with the collision band-pass force `f_c,H`, and roll/pitch.
//! Non-finite samples break a line instead of poisoning the axis range; an empty trace gives
//! empty panels with a note.

use std::fmt::Write as _;

use swarmdeck_sim::scenario::{ScenarioReport, TraceSample};

/// Figure width [px].
const WIDTH: f64 = 960.0;
/// Left margin, room for tick labels and the panel's axis label [px].
const MARGIN_LEFT: f64 = 78.0;
/// Right margin, room for the legend [px].
const MARGIN_RIGHT: f64 = 170.0;
/// Top margin, room for the title [px].
const MARGIN_TOP: f64 = 44.0;
/// Height of one panel's plot area [px].
const PANEL_HEIGHT: f64 = 150.0;
/// Gap between panels, room for the time tick labels [px].
const PANEL_GAP: f64 = 34.0;
/// Bottom margin below the last panel's tick labels, room for the time label [px].
const MARGIN_BOTTOM: f64 = 28.0;

/// Events of one kind closer together than this are drawn as one span [s].
const EVENT_MERGE_GAP_S: f64 = 0.25;
/// Closest two event labels may be on the top panel [px].
const EVENT_LABEL_SPACING_PX: f64 = 12.0;

/// Colours of the x, y, z axes (and roll, pitch).
const AXIS_COLOURS: [&str; 3] = ["#d62728", "#2ca02c", "#1f77b4"];

/// How a series is stroked.
#[derive(Clone, Copy)]
enum Stroke {
    Solid,
    Dashed,
    Dotted,
}

impl Stroke {
    fn dasharray(self) -> Option<&'static str> {
        match self {
            Self::Solid => None,
            Self::Dashed => Some("6 3"),
            Self::Dotted => Some("2 2"),
        }
    }
}

/// One line of a panel.
struct Series {
    label: &'static str,
    colour: &'static str,
    stroke: Stroke,
    width: f64,
    value: Box<dyn Fn(&TraceSample) -> f32>,
}

/// One panel of the figure.
struct Panel {
    y_label: &'static str,
    series: Vec<Series>,
}

fn position_panel(axis: usize, y_label: &'static str) -> Panel {
    Panel {
        y_label,
        series: vec![
            Series {
                label: "true position",
                colour: "#1f77b4",
                stroke: Stroke::Solid,
                width: 1.6,
                value: Box::new(move |s| s.position_m[axis]),
            },
            Series {
                label: "desired p_d",
                colour: "#ff7f0e",
                stroke: Stroke::Dashed,
                width: 1.4,
                value: Box::new(move |s| s.position_desired_m[axis]),
            },
            Series {
                label: "raw setpoint",
                colour: "#555555",
                stroke: Stroke::Dotted,
                width: 1.2,
                value: Box::new(move |s| s.setpoint_raw_m[axis]),
            },
        ],
    }
}

fn force_panel() -> Panel {
    const AXES: [&str; 3] = ["x", "y", "z"];
    const ESTIMATE: [&str; 3] = ["f̂_e x", "f̂_e y", "f̂_e z"];
    const COLLISION: [&str; 3] = ["f_c,H x", "f_c,H y", "f_c,H z"];
    let mut series = Vec::new();
    for axis in 0..AXES.len() {
        series.push(Series {
            label: ESTIMATE[axis],
            colour: AXIS_COLOURS[axis],
            stroke: Stroke::Solid,
            width: 1.4,
            value: Box::new(move |s| s.force_estimate_n[axis]),
        });
    }
    for axis in 0..AXES.len() {
        series.push(Series {
            label: COLLISION[axis],
            colour: AXIS_COLOURS[axis],
            stroke: Stroke::Dashed,
            width: 1.0,
            value: Box::new(move |s| s.collision_force_n[axis]),
        });
    }
    Panel {
        y_label: "force [N]",
        series,
    }
}

fn attitude_panel() -> Panel {
    Panel {
        y_label: "attitude [deg]",
        series: vec![
            Series {
                label: "roll",
                colour: AXIS_COLOURS[0],
                stroke: Stroke::Solid,
                width: 1.4,
                value: Box::new(|s| s.attitude_deg[0]),
            },
            Series {
                label: "pitch",
                colour: AXIS_COLOURS[1],
                stroke: Stroke::Solid,
                width: 1.4,
                value: Box::new(|s| s.attitude_deg[1]),
            },
        ],
    }
}

/// Renders drone 0's trace and events of `report` as a standalone SVG document.
pub fn render_report(report: &ScenarioReport) -> String {
    let title = format!(
        "{} — controller {}, seed {}, mocap tilt {}°",
        report.scenario, report.controller, report.seed, report.mocap_tilt_deg
    );
    let events: Vec<(f64, &str)> = report
        .events
        .iter()
        .filter(|e| e.drone == 0)
        .map(|e| (e.t_s, e.kind.as_str()))
        .collect();
    render(&title, &report.trace, &events)
}

/// Renders `trace` with `events` (`(t [s], name)`) as vertical lines, as a standalone SVG document.
pub fn render(title: &str, trace: &[TraceSample], events: &[(f64, &str)]) -> String {
    let panels = [
        position_panel(0, "x [m]"),
        position_panel(1, "y [m]"),
        position_panel(2, "z [m]"),
        force_panel(),
        attitude_panel(),
    ];
    let n_panels = panels.len() as f64;
    let last_bottom = MARGIN_TOP + n_panels * PANEL_HEIGHT + (n_panels - 1.0) * PANEL_GAP;
    // Below the last panel: its tick labels, then the time label.
    let height = last_bottom + 20.0 + MARGIN_BOTTOM;
    let plot_width = WIDTH - MARGIN_LEFT - MARGIN_RIGHT;

    let time_range = finite_range(trace.iter().map(|s| s.t_s))
        .map(|(lo, hi)| (lo, if hi > lo { hi } else { lo + 1.0 }))
        .unwrap_or((0.0, 1.0));
    let time_ticks = nice_ticks(time_range.0, time_range.1, 10);
    let to_x =
        |t: f64| MARGIN_LEFT + (t - time_range.0) / (time_range.1 - time_range.0) * plot_width;

    let spans = merge_events(events, time_range);

    let mut svg = String::with_capacity(64 * 1024 + trace.len() * 160);
    let _ = writeln!(
        svg,
        r#"<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{height}" viewBox="0 0 {WIDTH} {height}" font-family="sans-serif" font-size="11">
<rect width="100%" height="100%" fill="white"/>
<text x="{}" y="24" font-size="15" text-anchor="middle">{}</text>"#,
        MARGIN_LEFT + plot_width / 2.0,
        escape(title)
    );

    for (index, panel) in panels.iter().enumerate() {
        let top = MARGIN_TOP + index as f64 * (PANEL_HEIGHT + PANEL_GAP);
        let bottom = top + PANEL_HEIGHT;
        let value_range = finite_range(
            panel
                .series
                .iter()
                .flat_map(|series| trace.iter().map(|s| f64::from((series.value)(s)))),
        );
        let (lo, hi) = padded_range(value_range);
        let value_ticks = nice_ticks(lo, hi, 5);
        let (lo, hi) = (
            value_ticks.first().copied().unwrap_or(lo).min(lo),
            value_ticks.last().copied().unwrap_or(hi).max(hi),
        );
        let to_y = |v: f64| bottom - (v - lo) / (hi - lo) * PANEL_HEIGHT;

        let _ = writeln!(svg, r#"<g class="panel" id="panel-{index}">"#);
        // Grid and ticks.
        for &t in &time_ticks {
            let x = to_x(t);
            let _ = writeln!(
                svg,
                r##"<line x1="{x:.2}" y1="{top:.2}" x2="{x:.2}" y2="{bottom:.2}" stroke="#e5e5e5"/><line x1="{x:.2}" y1="{bottom:.2}" x2="{x:.2}" y2="{:.2}" stroke="black"/><text x="{x:.2}" y="{:.2}" text-anchor="middle">{}</text>"##,
                bottom + 4.0,
                bottom + 15.0,
                tick_label(t, &time_ticks)
            );
        }
        for &v in &value_ticks {
            let y = to_y(v);
            let _ = writeln!(
                svg,
                r##"<line x1="{MARGIN_LEFT:.2}" y1="{y:.2}" x2="{:.2}" y2="{y:.2}" stroke="#e5e5e5"/><line x1="{:.2}" y1="{y:.2}" x2="{MARGIN_LEFT:.2}" y2="{y:.2}" stroke="black"/><text x="{:.2}" y="{:.2}" text-anchor="end">{}</text>"##,
                MARGIN_LEFT + plot_width,
                MARGIN_LEFT - 4.0,
                MARGIN_LEFT - 6.0,
                y + 4.0,
                tick_label(v, &value_ticks)
            );
        }
        let _ = writeln!(
            svg,
            r#"<rect x="{MARGIN_LEFT:.2}" y="{top:.2}" width="{plot_width:.2}" height="{PANEL_HEIGHT:.2}" fill="none" stroke="black"/>"#
        );
        let label_x = 16.0;
        let label_y = top + PANEL_HEIGHT / 2.0;
        let _ = writeln!(
            svg,
            r#"<text x="{label_x:.2}" y="{label_y:.2}" text-anchor="middle" transform="rotate(-90 {label_x:.2} {label_y:.2})">{}</text>"#,
            escape(panel.y_label)
        );

        // Events: one dashed line each, or a shaded span for a burst of the same event.
        let mut last_label_x = f64::NEG_INFINITY;
        for span in &spans {
            let (x0, x1) = (to_x(span.start_s), to_x(span.end_s));
            let title = if span.count == 1 {
                format!("{} at {:.3} s", span.name, span.start_s)
            } else {
                format!(
                    "{} ×{}, {:.3} s to {:.3} s",
                    span.name, span.count, span.start_s, span.end_s
                )
            };
            let _ = write!(svg, r#"<g class="event"><title>{}</title>"#, escape(&title));
            if span.count > 1 {
                let _ = write!(
                    svg,
                    r##"<rect x="{x0:.2}" y="{top:.2}" width="{:.2}" height="{PANEL_HEIGHT:.2}" fill="#9467bd" fill-opacity="0.15"/>"##,
                    (x1 - x0).max(1.0)
                );
            }
            let _ = writeln!(
                svg,
                r##"<line x1="{x0:.2}" y1="{top:.2}" x2="{x0:.2}" y2="{bottom:.2}" stroke="#9467bd" stroke-width="1" stroke-dasharray="4 2"/></g>"##
            );
            // Labels on the top panel only, skipping any that would overlap the previous one.
            if index == 0 && x0 - last_label_x >= EVENT_LABEL_SPACING_PX {
                last_label_x = x0;
                let label = if span.count == 1 {
                    span.name.to_owned()
                } else {
                    format!("{} ×{}", span.name, span.count)
                };
                let _ = writeln!(
                    svg,
                    r##"<text x="{:.2}" y="{:.2}" fill="#9467bd" font-size="10" text-anchor="end" paint-order="stroke" stroke="white" stroke-width="3" transform="rotate(-90 {:.2} {:.2})">{}</text>"##,
                    x0 - 3.0,
                    top + 6.0,
                    x0 - 3.0,
                    top + 6.0,
                    escape(&label)
                );
            }
        }

        // Data.
        let _ = writeln!(
            svg,
            r#"<svg x="{MARGIN_LEFT:.2}" y="{top:.2}" width="{plot_width:.2}" height="{PANEL_HEIGHT:.2}" viewBox="{MARGIN_LEFT:.2} {top:.2} {plot_width:.2} {PANEL_HEIGHT:.2}" overflow="hidden">"#
        );
        for series in &panel.series {
            let points = trace.iter().map(|s| (s.t_s, f64::from((series.value)(s))));
            write_polylines(&mut svg, points, &to_x, &to_y, series);
        }
        svg.push_str("</svg>\n");
        if trace.is_empty() {
            let _ = writeln!(
                svg,
                r##"<text x="{:.2}" y="{:.2}" text-anchor="middle" fill="#888888">no data</text>"##,
                MARGIN_LEFT + plot_width / 2.0,
                top + PANEL_HEIGHT / 2.0
            );
        }

        // Legend.
        let legend_x = MARGIN_LEFT + plot_width + 14.0;
        for (row, series) in panel.series.iter().enumerate() {
            let y = top + 10.0 + row as f64 * 16.0;
            let dash = series
                .stroke
                .dasharray()
                .map(|d| format!(r#" stroke-dasharray="{d}""#))
                .unwrap_or_default();
            let _ = writeln!(
                svg,
                r#"<line x1="{legend_x:.2}" y1="{y:.2}" x2="{:.2}" y2="{y:.2}" stroke="{}" stroke-width="{}"{dash}/><text x="{:.2}" y="{:.2}">{}</text>"#,
                legend_x + 24.0,
                series.colour,
                series.width,
                legend_x + 30.0,
                y + 4.0,
                escape(series.label)
            );
        }
        svg.push_str("</g>\n");
    }
    let _ = writeln!(
        svg,
        r#"<text x="{:.2}" y="{:.2}" text-anchor="middle">time [s]</text>"#,
        MARGIN_LEFT + plot_width / 2.0,
        last_bottom + 34.0
    );
    svg.push_str("</svg>\n");
    svg
}

/// A run of events of one kind, each within [`EVENT_MERGE_GAP_S`] of the previous one.
#[derive(Debug, PartialEq)]
struct EventSpan<'a> {
    name: &'a str,
    start_s: f64,
    end_s: f64,
    count: usize,
}

/// Merges bursts of the same event into spans, drops non-finite and out-of-range times, and
/// returns the spans in time order.
fn merge_events<'a>(events: &[(f64, &'a str)], time_range: (f64, f64)) -> Vec<EventSpan<'a>> {
    let mut sorted: Vec<(f64, &str)> = events
        .iter()
        .copied()
        .filter(|&(t, _)| t.is_finite() && t >= time_range.0 && t <= time_range.1)
        .collect();
    sorted.sort_by(|a, b| a.1.cmp(b.1).then(a.0.total_cmp(&b.0)));
    let mut spans: Vec<EventSpan> = Vec::new();
    for (t, name) in sorted {
        match spans.last_mut() {
            Some(span) if span.name == name && t - span.end_s <= EVENT_MERGE_GAP_S => {
                span.end_s = t;
                span.count += 1;
            }
            _ => spans.push(EventSpan {
                name,
                start_s: t,
                end_s: t,
                count: 1,
            }),
        }
    }
    spans.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
    spans
}

/// Writes one `<polyline>` per run of finite points of `points`.
fn write_polylines(
    svg: &mut String,
    points: impl Iterator<Item = (f64, f64)>,
    to_x: &impl Fn(f64) -> f64,
    to_y: &impl Fn(f64) -> f64,
    series: &Series,
) {
    let dash = series
        .stroke
        .dasharray()
        .map(|d| format!(r#" stroke-dasharray="{d}""#))
        .unwrap_or_default();
    let mut run = String::new();
    let mut run_len = 0usize;
    let mut flush = |run: &mut String, run_len: &mut usize| {
        if *run_len > 0 {
            let _ = writeln!(
                svg,
                r#"<polyline fill="none" stroke="{}" stroke-width="{}"{dash} points="{}"/>"#,
                series.colour,
                series.width,
                run.trim_end()
            );
        }
        run.clear();
        *run_len = 0;
    };
    for (t, v) in points {
        if t.is_finite() && v.is_finite() {
            let _ = write!(run, "{:.2},{:.2} ", to_x(t), to_y(v));
            run_len += 1;
        } else {
            flush(&mut run, &mut run_len);
        }
    }
    flush(&mut run, &mut run_len);
}

/// Smallest and largest finite value, or `None` when there is none.
fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |range, v| match range {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// A value range with 5 % headroom, never empty.
fn padded_range(range: Option<(f64, f64)>) -> (f64, f64) {
    match range {
        None => (-1.0, 1.0),
        Some((lo, hi)) if hi - lo <= f64::EPSILON * lo.abs().max(1.0) * 16.0 => {
            let half = (lo.abs() * 0.1).max(0.1);
            (lo - half, hi + half)
        }
        Some((lo, hi)) => {
            let pad = (hi - lo) * 0.05;
            (lo - pad, hi + pad)
        }
    }
}

/// Round tick positions covering `[lo, hi]`, about `target` of them, on a 1/2/5 × 10^k step.
fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return Vec::new();
    }
    let raw = (hi - lo) / target.max(1) as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * magnitude)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * magnitude);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last)
        .map(|k| k as f64 * step)
        .map(|v| if v == 0.0 { 0.0 } else { v })
        .collect()
}

/// A tick label with as many decimals as the tick step needs.
fn tick_label(value: f64, ticks: &[f64]) -> String {
    let step = match ticks {
        [a, b, ..] => (b - a).abs(),
        _ => 1.0,
    };
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    let value = if value.abs() < step * 1e-9 {
        0.0
    } else {
        value
    };
    format!("{value:.decimals$}")
}

/// Escapes text for SVG content and attribute values.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmdeck_sim::scenario::ScenarioEvent;

    fn sample(t_s: f64) -> TraceSample {
        let s = t_s as f32;
        TraceSample {
            t_s,
            position_m: [s.sin(), s.cos(), 0.6],
            position_desired_m: [0.0, 1.0, 0.6],
            setpoint_raw_m: [0.0, 1.0, 0.6],
            force_estimate_n: [0.01 * s, -0.01 * s, 0.0],
            collision_force_n: [0.0; 3],
            attitude_deg: [2.0 * s.sin(), -s.cos(), 0.0],
            thrust_n: 0.3,
        }
    }

    fn trace(n: usize) -> Vec<TraceSample> {
        (0..n).map(|i| sample(i as f64 * 0.01)).collect()
    }

    /// Checks that every opened element is closed, in order (a small XML well-formedness check).
    fn assert_balanced(svg: &str) {
        let mut stack: Vec<String> = Vec::new();
        let mut rest = svg;
        while let Some(start) = rest.find('<') {
            let end = rest[start..].find('>').expect("unterminated tag") + start;
            let tag = &rest[start + 1..end];
            rest = &rest[end + 1..];
            if tag.starts_with('?') || tag.starts_with('!') {
                continue;
            }
            if let Some(name) = tag.strip_prefix('/') {
                assert_eq!(
                    stack.pop().as_deref(),
                    Some(name.trim()),
                    "mismatched </{name}>"
                );
            } else if !tag.ends_with('/') {
                let name = tag.split_whitespace().next().expect("empty tag");
                stack.push(name.to_owned());
            }
        }
        assert!(stack.is_empty(), "unclosed elements: {stack:?}");
    }

    #[test]
    fn renders_a_balanced_document_with_polylines_for_every_series() {
        let svg = render("hover", &trace(500), &[(1.5, "takeoff")]);
        assert!(svg.starts_with("<?xml"));
        assert!(svg.trim_end().ends_with("</svg>"));
        assert_balanced(&svg);
        // 3 position panels × 3 series + 6 force series + 2 attitude series.
        assert_eq!(svg.matches("<polyline").count(), 3 * 3 + 6 + 2);
        assert_eq!(svg.matches(r#"class="event""#).count(), 5);
        for label in [
            "x [m]",
            "y [m]",
            "z [m]",
            "force [N]",
            "attitude [deg]",
            "time [s]",
        ] {
            assert!(svg.contains(label), "missing label {label}");
        }
        for legend in [
            "true position",
            "desired p_d",
            "raw setpoint",
            "f̂_e x",
            "f_c,H z",
            "roll",
        ] {
            assert!(svg.contains(legend), "missing legend {legend}");
        }
    }

    #[test]
    fn empty_trace_renders_empty_panels() {
        let svg = render("empty", &[], &[(1.0, "landed")]);
        assert_balanced(&svg);
        assert_eq!(svg.matches("<polyline").count(), 0);
        assert_eq!(svg.matches("no data").count(), 5);
        assert!(!svg.contains("NaN"));
    }

    #[test]
    fn non_finite_samples_break_lines_and_never_reach_the_output() {
        let mut samples = trace(100);
        samples[50].position_m[0] = f32::NAN;
        samples[60].t_s = f64::NAN;
        samples[70].attitude_deg = [f32::INFINITY, f32::NEG_INFINITY, 0.0];
        for s in &mut samples[80..] {
            s.force_estimate_n = [f32::NAN; 3];
            s.collision_force_n = [f32::NAN; 3];
        }
        let svg = render("nan", &samples, &[(f64::NAN, "bad"), (0.5, "ok")]);
        assert_balanced(&svg);
        assert!(!svg.contains("NaN"));
        assert!(!svg.contains("inf"));
        // x true position: broken at 50 and 60 → 3 runs; other series broken at 60 → 2 runs.
        let baseline = render("nan", &trace(100), &[]).matches("<polyline").count();
        assert!(svg.matches("<polyline").count() > baseline);
    }

    #[test]
    fn all_nan_trace_does_not_panic() {
        let samples = vec![
            TraceSample {
                t_s: f64::NAN,
                position_m: [f32::NAN; 3],
                ..TraceSample::default()
            };
            10
        ];
        let svg = render("all nan", &samples, &[]);
        assert_balanced(&svg);
        assert!(!svg.contains("NaN"));
    }

    #[test]
    fn constant_and_single_sample_traces_get_a_usable_range() {
        let svg = render("one", &[TraceSample::default()], &[]);
        assert_balanced(&svg);
        assert!(!svg.contains("NaN"));
        assert_eq!(svg.matches("<polyline").count(), 3 * 3 + 6 + 2);
    }

    #[test]
    fn escapes_event_names_and_title() {
        let svg = render("a <b> & \"c\"", &trace(10), &[(0.05, "<weird&event>")]);
        assert_balanced(&svg);
        assert!(svg.contains("&lt;weird&amp;event&gt;"));
        assert!(!svg.contains("<weird"));
    }

    #[test]
    fn report_events_of_other_drones_are_not_drawn() {
        let report = ScenarioReport {
            scenario: "collision".into(),
            controller: "full".into(),
            trace: trace(200),
            events: vec![
                ScenarioEvent {
                    t_s: 1.0,
                    drone: 0,
                    kind: "collision".into(),
                },
                ScenarioEvent {
                    t_s: 1.2,
                    drone: 3,
                    kind: "collision".into(),
                },
            ],
            ..ScenarioReport::default()
        };
        let svg = render_report(&report);
        assert_balanced(&svg);
        assert_eq!(svg.matches(r#"class="event""#).count(), 5);
    }

    #[test]
    fn bursts_of_one_event_become_one_span() {
        let mut events: Vec<(f64, &str)> = (0..100)
            .map(|i| (2.0 + i as f64 * 0.02, "collision"))
            .collect();
        events.push((2.5, "landed"));
        events.push((4.5, "collision"));
        let spans = merge_events(&events, (0.0, 5.0));
        assert_eq!(spans.len(), 3);
        assert_eq!((spans[0].name, spans[0].count), ("collision", 100));
        assert!((spans[0].end_s - 3.98).abs() < 1e-9);
        assert_eq!((spans[1].name, spans[1].count), ("landed", 1));
        assert_eq!((spans[2].start_s, spans[2].count), (4.5, 1));
        let svg = render("burst", &trace(500), &events);
        assert_balanced(&svg);
        assert_eq!(svg.matches(r#"class="event""#).count(), 3 * 5);
        assert!(svg.contains("collision ×100"));
    }

    #[test]
    fn nice_ticks_are_round_and_cover_the_range() {
        assert_eq!(
            nice_ticks(0.0, 20.0, 10),
            vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0]
        );
        assert_eq!(
            nice_ticks(-0.12, 0.12, 5),
            vec![-0.1, -0.05, 0.0, 0.05, 0.1]
        );
        assert!(nice_ticks(1.0, 1.0, 5).is_empty());
        assert!(nice_ticks(f64::NAN, 1.0, 5).is_empty());
    }
}
