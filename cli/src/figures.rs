//! SVG figures of a simulated trajectory (plotters), drawn by `quadcable sim` from the data of
//! `quadcable_sim::run`: the four panels of the paper's Fig. 2, a snapshot strip like Fig. 3 in a
//! 3D projection, the link tensions, and the link-deflection angles of two controllers side by
//! side (Fig. 6); for tracking scenarios the payload path against its reference (top and side
//! views) and the payload error of every run against time (log scale).

use nalgebra::Vector3;
use plotters::prelude::*;
use quadcable_sim::run::{deflection_deg, Record, Trajectory};

/// A figure could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {name}: {reason}")]
pub struct FigureError {
    /// The figure's name.
    pub name: String,
    /// The drawing backend's error.
    pub reason: String,
}

/// Width of the time-series figures (pixels).
pub(crate) const WIDTH: u32 = 900;
/// Height of one row of a stacked time-series figure (pixels).
pub(crate) const ROW: u32 = 220;
pub(crate) const BLUE_LINE: RGBColor = RGBColor(31, 90, 200);
/// The red of the figures' lines (the second series, a limit).
pub const RED_LINE: RGBColor = RGBColor(210, 40, 40);
const GREEN_LINE: RGBColor = RGBColor(30, 150, 60);

/// The colour of run `i` of a scenario in every figure that shows several runs: the primary
/// run blue, the comparison green (red is the reference).
pub fn run_color(i: usize) -> RGBColor {
    [BLUE_LINE, GREEN_LINE][i % 2]
}

/// Largest magnitude drawn: beyond it values are clipped, so that every axis range and its
/// span are finite (plotters' tick search does not end on an infinite span).
const DRAWN: f64 = 1e300;

/// A value as drawn: clipped to `[-DRAWN, DRAWN]`; `None` (a gap) when not a number.
fn drawn(y: f64) -> Option<f64> {
    (!y.is_nan()).then(|| y.clamp(-DRAWN, DRAWN))
}

/// An axis range around `[lo, hi]` with `pad` of its span on either side, finite and of
/// positive width whatever the data (`(-1, 1)` without data).
pub fn padded(lo: f64, hi: f64, pad: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return (-1.0, 1.0);
    }
    let (lo, hi) = (lo.clamp(-DRAWN, DRAWN), hi.clamp(-DRAWN, DRAWN));
    // Halves first: no overflow for spans up to 2 DRAWN.
    let mid = 0.5 * lo + 0.5 * hi;
    let half = (0.5 * hi - 0.5 * lo).max(1e-9 * mid.abs()).max(1e-12);
    let half = half * (1.0 + 2.0 * pad);
    (mid - half, mid + half)
}

/// One line of a chart.
pub(crate) struct Line {
    pub(crate) label: String,
    pub(crate) color: RGBColor,
    pub(crate) points: Vec<(f64, f64)>,
}

pub(crate) fn pick(i: usize) -> RGBColor {
    let (r, g, b) = Palette99::pick(i).to_rgba().rgb();
    RGBColor(r, g, b)
}

pub(crate) fn fig_err<E: std::fmt::Display>(name: &str) -> impl Fn(E) -> FigureError + '_ {
    move |e| FigureError {
        name: name.to_string(),
        reason: e.to_string(),
    }
}

fn y_range(lines: &[Line]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for l in lines {
        for &(_, y) in &l.points {
            if y.is_finite() {
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
    }
    padded(lo, hi, 0.06)
}

/// One row of a stacked figure: its y label, lines and an optional fixed y range.
pub(crate) struct Row {
    y_label: String,
    lines: Vec<Line>,
    y_range: Option<(f64, f64)>,
}

pub(crate) fn row(y_label: impl Into<String>, lines: Vec<Line>) -> Row {
    Row {
        y_label: y_label.into(),
        lines,
        y_range: None,
    }
}

/// A figure of stacked time-series rows sharing the time axis.
pub(crate) fn stacked(
    name: &str,
    title: &str,
    t_final: f64,
    rows: Vec<Row>,
) -> Result<String, FigureError> {
    let mut svg = String::new();
    {
        let err = fig_err(name);
        let height = 40
            + if rows.len() == 1 {
                2 * ROW
            } else {
                ROW * rows.len() as u32
            };
        let root = SVGBackend::with_string(&mut svg, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(&err)?;
        let root = root.titled(title, ("sans-serif", 20)).map_err(&err)?;
        let areas = root.split_evenly((rows.len(), 1));
        for (area, row) in areas.iter().zip(rows) {
            let (y_label, lines) = (row.y_label, row.lines);
            let (lo, hi) = row.y_range.unwrap_or_else(|| y_range(&lines));
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .x_label_area_size(32)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..t_final, lo..hi)
                .map_err(&err)?;
            chart
                .configure_mesh()
                .x_desc("t [s]")
                .y_desc(y_label.as_str())
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(&err)?;
            for l in lines {
                let color = l.color;
                let drawn = chart
                    .draw_series(LineSeries::new(l.points, color.stroke_width(2)))
                    .map_err(&err)?;
                if !l.label.is_empty() {
                    drawn.label(l.label).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                    });
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(&err)?;
        }
        root.present().map_err(&err)?;
    }
    Ok(svg)
}

/// A signal over the records, each value as drawn ([`drawn`]; not-a-number values left out).
fn series(tr: &Trajectory, f: impl Fn(&Record) -> f64) -> Vec<(f64, f64)> {
    tr.records
        .iter()
        .filter_map(|r| drawn(f(r)).map(|y| (r.t, y)))
        .collect()
}

fn t_final(tr: &Trajectory) -> f64 {
    tr.t_end().map_or(1.0, |t| t.max(1e-9))
}

/// Fig. 2(a): the quadrotor position `x` (blue) and `x_d` (red), one row per component.
pub fn position(tr: &Trajectory) -> Result<String, FigureError> {
    let rows = (0..3)
        .map(|k| {
            row(
                format!("x{} [m]", k + 1),
                vec![
                    Line {
                        label: format!("x{}", k + 1),
                        color: BLUE_LINE,
                        points: series(tr, |r| r.state.x[k]),
                    },
                    Line {
                        label: format!("x_d{}", k + 1),
                        color: RED_LINE,
                        points: series(tr, |r| r.x_d[k]),
                    },
                ],
            )
        })
        .collect();
    stacked(
        "position",
        "Quadrotor position x (blue), x_d (red)",
        t_final(tr),
        rows,
    )
}

/// Fig. 2(b): `e_q = sum |q_i - e3|` and `e_omega = sum |omega_i|`; with a payload trajectory
/// against its flat state, `sum |q_i - q_i(t)|` and `sum |omega_i - omega_i(t)|`.
pub fn link_errors(tr: &Trajectory) -> Result<String, FigureError> {
    let moving = tr.records.first().is_some_and(|r| r.link_ref.is_some());
    let (q, w) = if moving {
        (
            "e_q = sum |q_i - q_i(t)|",
            "e_omega = sum |omega_i - omega_i(t)|",
        )
    } else {
        ("e_q = sum |q_i - e3|", "e_omega = sum |omega_i|")
    };
    let rows = vec![
        row(
            "e_q",
            vec![Line {
                label: q.into(),
                color: BLUE_LINE,
                points: series(tr, Record::e_q),
            }],
        ),
        row(
            "e_omega [rad/s]",
            vec![Line {
                label: w.into(),
                color: BLUE_LINE,
                points: series(tr, Record::e_omega),
            }],
        ),
    ];
    stacked(
        "link-errors",
        "Direction error e_q and angular velocity error e_omega of the links",
        t_final(tr),
        rows,
    )
}

/// Fig. 2(c): the body angular velocity `Omega` (blue) and the commanded `Omega_c` (red).
pub fn angular_velocity(tr: &Trajectory) -> Result<String, FigureError> {
    let rows = (0..3)
        .map(|k| {
            row(
                format!("Omega{} [rad/s]", k + 1),
                vec![
                    Line {
                        label: format!("Omega{}", k + 1),
                        color: BLUE_LINE,
                        points: series(tr, |r| r.state.omega_body[k]),
                    },
                    Line {
                        label: format!("Omega_c{}", k + 1),
                        color: RED_LINE,
                        points: series(tr, |r| r.command.omega_c[k]),
                    },
                ],
            )
        })
        .collect();
    stacked(
        "angular-velocity",
        "Quadrotor angular velocity Omega (blue), Omega_c (red)",
        t_final(tr),
        rows,
    )
}

/// Fig. 2(d): the control force `u = -f R e3` on the quadrotor (inertial frame).
pub fn force(tr: &Trajectory) -> Result<String, FigureError> {
    let rows = (0..3)
        .map(|k| {
            row(
                format!("u{} [N]", k + 1),
                vec![Line {
                    label: format!("u{} = (-f R e3){}", k + 1, k + 1),
                    color: BLUE_LINE,
                    points: series(tr, |r| -r.command.f * (r.state.r * Vector3::z())[k]),
                }],
            )
        })
        .collect();
    stacked("force", "Control force u = -f R e3", t_final(tr), rows)
}

/// The link tensions `T_i` over time (a slack cable is `T_i <= 0`).
pub fn tensions(tr: &Trajectory) -> Result<String, FigureError> {
    let n = tr.records.first().map_or(0, |r| r.tension.len());
    let mut lines: Vec<Line> = (0..n)
        .map(|i| Line {
            label: format!("T{}", i + 1),
            color: pick(i),
            points: series(tr, |r| r.tension[i]),
        })
        .collect();
    lines.push(Line {
        label: "0 (slack below)".into(),
        color: RGBColor(120, 120, 120),
        points: vec![(0.0, 0.0), (t_final(tr), 0.0)],
    });
    stacked(
        "tensions",
        "Link tensions T_i (positive: the link pulls its ends together)",
        t_final(tr),
        vec![row("T [N]", lines)],
    )
}

/// Fig. 6: link deflection angles of two runs, one row each, on the same axes.
pub fn deflection_comparison(
    a: (&str, &Trajectory),
    b: (&str, &Trajectory),
) -> Result<String, FigureError> {
    let tf = t_final(a.1).max(t_final(b.1));
    let lines = |tr: &Trajectory| -> Vec<Line> {
        let n = tr.records.first().map_or(0, |r| r.state.q.len());
        (0..n)
            .map(|i| Line {
                label: format!("link {}", i + 1),
                color: if n == 1 { BLUE_LINE } else { pick(i) },
                points: series(tr, |r| deflection_deg(&r.state.q[i])),
            })
            .collect()
    };
    let (la, lb) = (lines(a.1), lines(b.1));
    // The same y range in both rows, from 0.
    let hi = la
        .iter()
        .chain(&lb)
        .flat_map(|l| l.points.iter().map(|p| p.1))
        .fold(0.0, f64::max);
    let range = Some((0.0, 1.06 * hi.max(1e-6)));
    stacked(
        "deflection",
        "Link deflection angle from the vertical, acos(q_i . e3)",
        tf,
        vec![
            Row {
                y_label: format!("{} [deg]", a.0),
                lines: la,
                y_range: range,
            },
            Row {
                y_label: format!("{} [deg]", b.0),
                lines: lb,
                y_range: range,
            },
        ],
    )
}

/// A tracking run's payload error against time on a log scale, every run in one chart (the
/// side-by-side comparison of tracking and the set-point chase), in the runs' colours. Errors
/// below `1e-16` m, or more than 100 decades below the largest, are drawn at the bottom of the
/// axis; when an error is not finite, or above the drawable range, the axis is linear.
pub fn payload_error(runs: &[(&str, &Trajectory)]) -> Result<String, FigureError> {
    let name = "payload-error";
    let err = fig_err(name);
    const FLOOR: f64 = 1e-16;
    const DECADES: i32 = 100;
    let raw: Vec<Vec<(f64, f64)>> = runs
        .iter()
        .map(|(_, tr)| {
            tr.records
                .iter()
                .filter_map(|r| r.payload_error.map(|e| (r.t, e)))
                .collect()
        })
        .collect();
    let log = raw
        .iter()
        .flatten()
        .all(|&(_, e)| e.is_finite() && e <= DRAWN);
    let lines: Vec<Line> = runs
        .iter()
        .zip(&raw)
        .enumerate()
        .map(|(i, ((label, _), points))| Line {
            label: label.to_string(),
            color: run_color(i),
            points: points
                .iter()
                .filter_map(|&(t, e)| drawn(e).map(|e| (t, if log { e.max(FLOOR) } else { e })))
                .collect(),
        })
        .collect();
    let tf = runs.iter().map(|(_, tr)| t_final(tr)).fold(1e-9, f64::max);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, 2 * ROW + 40)).into_drawing_area();
        root.fill(&WHITE).map_err(&err)?;
        let title = if log {
            "Payload error |x_n - x_n(t)| (log scale)"
        } else {
            "Payload error |x_n - x_n(t)| (linear scale: an error is out of the log range)"
        };
        let root = root.titled(title, ("sans-serif", 20)).map_err(&err)?;
        let builder = |root| {
            let mut b = ChartBuilder::on(root);
            b.margin(8).x_label_area_size(32).y_label_area_size(80);
            b
        };
        macro_rules! draw {
            ($chart:expr, $lines:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc("t [s]")
                    .y_desc("payload error [m]")
                    .y_label_formatter(&|y| format!("{y:.0e}"))
                    .light_line_style(RGBColor(235, 235, 235))
                    .draw()
                    .map_err(&err)?;
                for l in $lines {
                    let color = l.color;
                    chart
                        .draw_series(LineSeries::new(l.points, color.stroke_width(2)))
                        .map_err(&err)?
                        .label(l.label)
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                        });
                }
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::LowerRight)
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .draw()
                    .map_err(&err)?;
            }};
        }
        if log {
            let (lo, hi) = lines
                .iter()
                .flat_map(|l| l.points.iter().map(|p| p.1))
                .fold((f64::INFINITY, 0.0_f64), |(a, b), y| (a.min(y), b.max(y)));
            let (lo, hi) = if lo.is_finite() && hi > 0.0 {
                (lo / 3.0, (hi * 3.0).max(lo * 10.0))
            } else {
                (FLOOR, 1.0)
            };
            // At most DECADES decades (plotters' tick search needs a finite ratio); smaller
            // errors are drawn at the bottom of the axis.
            let lo = lo.max(hi * 10f64.powi(-DECADES));
            let lines: Vec<Line> = lines
                .into_iter()
                .map(|l| Line {
                    points: l.points.into_iter().map(|(t, e)| (t, e.max(lo))).collect(),
                    ..l
                })
                .collect();
            draw!(
                builder(&root)
                    .build_cartesian_2d(0.0..tf, (lo..hi).log_scale())
                    .map_err(&err)?,
                lines
            );
        } else {
            let (lo, hi) = y_range(&lines);
            draw!(
                builder(&root)
                    .build_cartesian_2d(0.0..tf, lo..hi)
                    .map_err(&err)?,
                lines
            );
        }
        root.present().map_err(&err)?;
    }
    Ok(svg)
}

/// A chart of one view of a path figure, metres on both axes.
pub(crate) type ViewChart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// One view of a path figure on `area`: axes padded by 8 % around `points` (at least 1 mm),
/// captioned, with its mesh; `None` when no point is finite.
pub(crate) fn view_chart<'a, 'b>(
    area: &'a DrawingArea<SVGBackend<'b>, plotters::coord::Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    points: impl Iterator<Item = (f64, f64)>,
    err: &dyn Fn(DrawingAreaErrorKind<std::io::Error>) -> FigureError,
) -> Result<Option<ViewChart<'a, 'b>>, FigureError> {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in points.filter(|p| p.0.is_finite() && p.1.is_finite()) {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if !(x0.is_finite() && y0.is_finite()) {
        return Ok(None);
    }
    let pad = |a: f64, b: f64| {
        let (lo, hi) = padded(a, b, 0.08);
        // At least a millimetre across.
        let mid = 0.5 * lo + 0.5 * hi;
        (lo.min(mid - 5e-4), hi.max(mid + 5e-4))
    };
    let ((x0, x1), (y0, y1)) = (pad(x0, x1), pad(y0, y1));
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(32)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    Ok(Some(chart))
}

/// The payload path `x_n` of every run in the runs' colours (the primary blue, the comparison
/// green) against its reference `x_n(t)` (red), top view (`x`-`y`) and side view (`x` against
/// the height `-z`, `e3` down).
pub fn payload_path(runs: &[(&str, &Trajectory)]) -> Result<String, FigureError> {
    let name = "payload-path";
    let err = fig_err(name);
    let Some((_, first)) = runs.first() else {
        return Err(FigureError {
            name: name.into(),
            reason: "no run".into(),
        });
    };
    type View = fn(&Vector3<f64>) -> (f64, f64);
    let views: [(&str, &str, &str, View); 2] = [
        ("top view", "x [m]", "y [m]", |p| (p[0], p[1])),
        ("side view", "x [m]", "height -z [m]", |p| (p[0], -p[2])),
    ];
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, 2 * ROW + 120)).into_drawing_area();
        root.fill(&WHITE).map_err(&err)?;
        let root = root
            .titled(
                "Payload path x_n against its reference x_n(t) (red)",
                ("sans-serif", 20),
            )
            .map_err(&err)?;
        let areas = root.split_evenly((1, 2));
        for (area, (title, xl, yl, view)) in areas.iter().zip(views) {
            let shown = |p: (f64, f64)| Some((drawn(p.0)?, drawn(p.1)?));
            let reference: Vec<(f64, f64)> = first
                .records
                .iter()
                .filter_map(|r| r.payload_ref.and_then(|p| shown(view(&p))))
                .collect();
            let paths: Vec<Vec<(f64, f64)>> = runs
                .iter()
                .map(|(_, tr)| {
                    tr.records
                        .iter()
                        .filter_map(|r| shown(view(&r.payload)))
                        .collect()
                })
                .collect();
            let all = reference.iter().chain(paths.iter().flatten()).copied();
            let Some(mut chart) = view_chart(area, title, xl, yl, all, &err)? else {
                continue;
            };
            chart
                .draw_series(LineSeries::new(reference, RED_LINE.stroke_width(3)))
                .map_err(&err)?
                .label("reference x_n(t)")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], RED_LINE));
            for (i, ((label, _), path)) in runs.iter().zip(paths).enumerate() {
                let color = run_color(i);
                chart
                    .draw_series(LineSeries::new(path, color.stroke_width(1)))
                    .map_err(&err)?
                    .label(label.to_string())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color));
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(&err)?;
        }
        root.present().map_err(&err)?;
    }
    Ok(svg)
}

/// Orthographic projection of an inertial point (`e3` down) for the snapshot strip: a camera at
/// elevation 20 degrees whose horizontal viewing direction has azimuth `az`; screen `y` is up.
fn project(az: f64, p: &Vector3<f64>) -> (f64, f64) {
    let el = 20f64.to_radians();
    let right = Vector3::new(-az.sin(), az.cos(), 0.0);
    let forward = Vector3::new(az.cos(), az.sin(), 0.0);
    let up = Vector3::new(0.0, 0.0, -1.0) * el.cos() + forward * el.sin();
    (p.dot(&right), p.dot(&up))
}

/// Fig. 3: snapshots of the quadrotor (arms along `b1`, `b2`, the thrust axis `-b3`) and the
/// links (point masses, the payload larger) at the snapshot times, in one orthographic 3D
/// projection (elevation 20 degrees, the largest swing of the payload 30 degrees off the screen
/// plane); `x` marks `x_d`.
pub fn snapshots(tr: &Trajectory, li: &[f64]) -> Result<String, FigureError> {
    let name = "snapshots";
    let err = fig_err(name);
    let snaps: Vec<&Record> = tr.snapshots().collect();
    let cable: f64 = li.iter().sum();
    let arm = 0.3 * cable.max(0.1);
    // View the largest horizontal swing of the payload 30 degrees off the screen plane.
    let swing = snaps
        .iter()
        .map(|r| {
            let mut d = Vector3::zeros();
            for (l, q) in li.iter().zip(&r.state.q) {
                d += *l * q;
            }
            Vector3::new(d.x, d.y, 0.0)
        })
        .max_by(|a, b| a.norm().total_cmp(&b.norm()))
        .filter(|d| d.norm() > 1e-9)
        .unwrap_or_else(Vector3::x);
    let az = swing.y.atan2(swing.x) - 60f64.to_radians();
    let project = |p: &Vector3<f64>| project(az, p);
    struct Shape {
        t: f64,
        arms: Vec<[(f64, f64); 2]>,
        chain: Vec<(f64, f64)>,
    }
    let shapes: Vec<Shape> = snaps
        .iter()
        .map(|r| {
            let s = &r.state;
            let b = |k: usize| s.r.column(k).into_owned();
            let ends = [
                [s.x + arm * b(0), s.x - arm * b(0)],
                [s.x + arm * b(1), s.x - arm * b(1)],
                [s.x, s.x - 0.5 * arm * b(2)],
            ];
            let mut chain = vec![project(&s.x)];
            let mut p = s.x;
            for (l, q) in li.iter().zip(&s.q) {
                p += *l * q;
                chain.push(project(&p));
            }
            Shape {
                t: r.t,
                arms: ends
                    .iter()
                    .map(|e| [project(&e[0]), project(&e[1])])
                    .collect(),
                chain,
            }
        })
        .collect();
    let target = project(&tr.x_d);
    let (mut x0, mut x1, mut y0, mut y1) = (target.0, target.0, target.1, target.1);
    for sh in &shapes {
        for &(x, y) in sh.chain.iter().chain(sh.arms.iter().flatten()) {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    // A finite box (a state far out, or not finite, is clipped to the drawable range).
    let ((x0, x1), (y0, y1)) = (padded(x0, x1, 0.0), padded(y0, y1, 0.0));
    let cols = shapes.len().clamp(1, 5);
    let rows = shapes.len().div_ceil(cols).max(1);
    let (pw, ph) = (220u32, 240u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (pw * cols as u32, ph * rows as u32 + 40))
            .into_drawing_area();
        root.fill(&WHITE).map_err(&err)?;
        let root = root
            .titled("Snapshots of the controlled maneuver", ("sans-serif", 20))
            .map_err(&err)?;
        // Equal aspect: the data box is widened to the panel's aspect (the caption takes 24 px).
        let (w, h) = (
            (0.5 * x1 - 0.5 * x0).max(5e-7) * 2.3,
            (0.5 * y1 - 0.5 * y0).max(5e-7) * 2.3,
        );
        let aspect = pw as f64 / (ph as f64 - 24.0);
        let (w, h) = if w / h > aspect {
            (w, w / aspect)
        } else {
            (h * aspect, h)
        };
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let panels = root.split_evenly((rows, cols));
        for (area, sh) in panels.iter().zip(&shapes) {
            let mut chart = ChartBuilder::on(area)
                .margin(4)
                .caption(format!("t = {}", sh.t), ("sans-serif", 14))
                .build_cartesian_2d(cx - w / 2.0..cx + w / 2.0, cy - h / 2.0..cy + h / 2.0)
                .map_err(&err)?;
            chart
                .plotting_area()
                .fill(&RGBColor(248, 248, 252))
                .map_err(&err)?;
            chart
                .draw_series(std::iter::once(Cross::new(
                    target,
                    5,
                    RED_LINE.stroke_width(1),
                )))
                .map_err(&err)?;
            for seg in &sh.arms {
                chart
                    .draw_series(LineSeries::new(seg.to_vec(), BLACK.stroke_width(3)))
                    .map_err(&err)?;
            }
            chart
                .draw_series(LineSeries::new(sh.chain.clone(), BLUE_LINE.stroke_width(2)))
                .map_err(&err)?;
            let last = sh.chain.len().saturating_sub(1);
            chart
                .draw_series(sh.chain.iter().enumerate().skip(1).map(|(k, &p)| {
                    let r = if k == last { 5 } else { 3 };
                    Circle::new(p, r, BLUE_LINE.filled())
                }))
                .map_err(&err)?;
        }
        root.present().map_err(&err)?;
    }
    Ok(svg)
}
