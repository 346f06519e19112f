//! SVG figures of a simulated trajectory (plotters), drawn by `quadcable sim` from the data of
//! `quadcable_sim::run`: the four panels of the paper's Fig. 2, a snapshot strip like Fig. 3 in a
//! 3D projection, the link tensions, and the link-deflection angles of two controllers side by
//! side (Fig. 6); for tracking scenarios the payload path against its reference (top and side
//! views) and the payload error of every run against time (log scale).

use nalgebra::Vector3;
use plotters::prelude::*;
use quadcable_sim::run::{deflection_deg, e_omega, e_q, Record, Trajectory};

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
pub(crate) const RED_LINE: RGBColor = RGBColor(210, 40, 40);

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

pub(crate) fn fig_err<E: std::fmt::Debug>(name: &str) -> impl Fn(E) -> FigureError + '_ {
    move |e| FigureError {
        name: name.to_string(),
        reason: format!("{e:?}"),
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
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = (hi - lo).max(1e-9 * hi.abs().max(lo.abs()).max(1e-12));
    (lo - 0.06 * span, hi + 0.06 * span)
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

fn series(tr: &Trajectory, f: impl Fn(&Record) -> f64) -> Vec<(f64, f64)> {
    tr.records.iter().map(|r| (r.t, f(r))).collect()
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

/// Fig. 2(b): `e_q = sum |q_i - e3|` and `e_omega = sum |omega_i|`.
pub fn link_errors(tr: &Trajectory) -> Result<String, FigureError> {
    let rows = vec![
        row(
            "e_q",
            vec![Line {
                label: "e_q = sum |q_i - e3|".into(),
                color: BLUE_LINE,
                points: series(tr, |r| e_q(&r.state)),
            }],
        ),
        row(
            "e_omega [rad/s]",
            vec![Line {
                label: "e_omega = sum |omega_i|".into(),
                color: BLUE_LINE,
                points: series(tr, |r| e_omega(&r.state)),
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
/// side-by-side comparison of tracking and the set-point chase).
pub fn payload_error(runs: &[(&str, &Trajectory)]) -> Result<String, FigureError> {
    let name = "payload-error";
    let err = fig_err(name);
    const FLOOR: f64 = 1e-16;
    let lines: Vec<Line> = runs
        .iter()
        .enumerate()
        .map(|(i, (label, tr))| Line {
            label: label.to_string(),
            color: [BLUE_LINE, RED_LINE][i % 2],
            points: tr
                .records
                .iter()
                .filter_map(|r| r.payload_error.map(|e| (r.t, e.max(FLOOR))))
                .collect(),
        })
        .collect();
    let tf = runs.iter().map(|(_, tr)| t_final(tr)).fold(1e-9, f64::max);
    let (lo, hi) = lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.1))
        .fold((f64::INFINITY, 0.0_f64), |(a, b), y| (a.min(y), b.max(y)));
    let (lo, hi) = if lo.is_finite() && hi > 0.0 {
        (lo / 3.0, (hi * 3.0).max(lo * 10.0))
    } else {
        (FLOOR, 1.0)
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, 2 * ROW + 40)).into_drawing_area();
        root.fill(&WHITE).map_err(&err)?;
        let root = root
            .titled(
                "Payload error |x_n - x_n(t)| (log scale)",
                ("sans-serif", 20),
            )
            .map_err(&err)?;
        let mut chart = ChartBuilder::on(&root)
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..tf, (lo..hi).log_scale())
            .map_err(&err)?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc("payload error [m]")
            .y_label_formatter(&|y| format!("{y:.0e}"))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(&err)?;
        for l in lines {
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
        let m = 0.08 * (b - a).max(1e-3);
        (a - m, b + m)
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

/// The payload path `x_n` (blue; the comparison run green) against its reference `x_n(t)`
/// (red), top view (`x`-`y`) and side view (`x` against the height `-z`, `e3` down).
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
    let colors = [BLUE_LINE, RGBColor(30, 150, 60)];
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
            let reference: Vec<(f64, f64)> = first
                .records
                .iter()
                .filter_map(|r| r.payload_ref.map(|p| view(&p)))
                .collect();
            let paths: Vec<Vec<(f64, f64)>> = runs
                .iter()
                .map(|(_, tr)| tr.records.iter().map(|r| view(&r.payload)).collect())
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
                let color = colors[i % 2];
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
        let (w, h) = ((x1 - x0).max(1e-6) * 1.15, (y1 - y0).max(1e-6) * 1.15);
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

#[cfg(test)]
mod tests {
    use super::*;
    use quadcable_sim::report::{self, Runs, SimOptions};
    use quadcable_sim::scenario::Scenario;

    fn simulate(name: &str, t_final: f64) -> (Scenario, Runs) {
        let mut opts = SimOptions::new(name);
        opts.t_final = Some(t_final);
        let s = report::prepare(&opts).expect("options");
        let runs = report::run(&s, opts.sample_every, &mut |_| {}).expect("run");
        (s, runs)
    }

    fn is_svg(svg: &str) -> bool {
        svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>")
    }

    #[test]
    fn every_figure_is_a_whole_svg_with_its_title() {
        let (_, runs) = simulate("paper-n5", 0.3);
        let tr = &runs.primary;
        let figures: [(Result<String, FigureError>, &str); 5] = [
            (position(tr), "Quadrotor position x (blue), x_d (red)"),
            (link_errors(tr), "e_omega = sum |omega_i|"),
            (angular_velocity(tr), "Omega_c3"),
            (force(tr), "Control force u = -f R e3"),
            (tensions(tr), "T5"),
        ];
        for (svg, text) in figures {
            let svg = svg.expect("drawn");
            assert!(is_svg(&svg), "{}", &svg[..svg.len().min(80)]);
            assert!(svg.contains(text), "{text}");
        }
    }

    #[test]
    fn the_snapshot_strip_shows_the_snapshot_times_of_the_run() {
        let (s, runs) = simulate("paper-n5", 1.05);
        let svg = snapshots(&runs.primary, &s.params.li).expect("drawn");
        assert!(is_svg(&svg));
        // The paper's times up to t_final, none after.
        for t in ["t = 0\n", "t = 0.2\n", "t = 0.42\n", "t = 0.9\n"] {
            assert!(svg.contains(t), "{t:?}");
        }
        assert!(!svg.contains("t = 1.3") && !svg.contains("t = 10"));
        assert_eq!(runs.primary.snapshots().count(), 11);
    }

    #[test]
    fn fig6_shows_case_i_above_case_ii() {
        let (_, runs) = simulate("experiment-n1", 0.5);
        let [first, second] = runs.comparison_pair().expect("a comparison");
        let svg = deflection_comparison(first, second).expect("drawn");
        assert!(is_svg(&svg));
        let at = |label: &str| svg.find(label).unwrap_or_else(|| panic!("{label}"));
        assert!(at("baseline (Case I) [deg]") < at("proposed (Case II) [deg]"));
        assert!(svg.contains("link 1"));
    }

    #[test]
    fn the_payload_figures_show_both_runs_and_the_reference() {
        let (_, runs) = simulate("lissajous-n5", 0.3);
        let c = runs.comparison.as_ref().expect("the chase");
        let both = [("tracking", &runs.primary), ("proposed (chasing)", c)];
        let path = payload_path(&both).expect("drawn");
        assert!(is_svg(&path));
        for text in [
            "top view",
            "side view",
            "reference x_n(t)",
            "proposed (chasing)",
        ] {
            assert!(path.contains(text), "{text}");
        }
        let err = payload_error(&both).expect("drawn");
        assert!(is_svg(&err) && err.contains("log scale") && err.contains("tracking"));
        // A set-point run has no payload reference: the figures have nothing to draw but draw.
        let (_, paper) = simulate("paper-n5", 0.1);
        assert!(is_svg(
            &payload_error(&[("proposed", &paper.primary)]).expect("drawn")
        ));
    }
}
