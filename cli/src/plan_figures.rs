//! The figures of `quadcable plan`: the planned payload path (top and side views, the waypoints
//! marked) and, from the flat map along the plan, the tension of every link with the margin,
//! the thrust with its bounds, the tilt and `|Omega|` with their limits.

use plotters::prelude::*;
use quadcable_plan::{Quantity, Sample};

use crate::figures::{
    fig_err, pick, row, stacked, view_chart, FigureError, Line, BLUE_LINE, RED_LINE, ROW, WIDTH,
};
use crate::plan::Planned;

/// A horizontal line at `y` over the plan's time span.
fn bound(label: &str, y: f64, t: (f64, f64)) -> Line {
    Line {
        label: label.into(),
        color: BLACK,
        points: vec![(t.0, y), (t.1, y)],
    }
}

fn values(samples: &[(f64, Option<Sample>)], f: impl Fn(&Sample) -> f64) -> Vec<(f64, f64)> {
    samples
        .iter()
        .filter_map(|(t, s)| s.as_ref().map(|s| (*t, f(s))))
        .collect()
}

/// Every figure, named as written.
pub fn all(
    p: &Planned,
    samples: &[(f64, Option<Sample>)],
) -> Result<Vec<(&'static str, String)>, FigureError> {
    let (t0, t1) = p.waypoints.plan_ref().payload.span();
    let span = (t0.min(0.0), t1);
    let t_end = t1.max(1e-9);
    let limit = |q: Quantity| p.margins.limit(q);
    let n = p.params.links();

    let mut tension: Vec<Line> = (1..=n)
        .map(|i| Line {
            label: format!("T_{i}"),
            color: pick(i - 1),
            points: values(samples, |s| s.tension[i - 1]),
        })
        .collect();
    tension.push(bound("margin", p.margins.tension_min, span));
    let tensions = stacked(
        "plan-tensions",
        "Link tensions along the plan, and the margin",
        t_end,
        vec![row("T_i [N]", tension)],
    )?;

    let mut thrust = vec![Line {
        label: "f".into(),
        color: BLUE_LINE,
        points: values(samples, |s| s.thrust),
    }];
    for (label, q) in [
        ("f_min", Quantity::ThrustMin),
        ("f_max", Quantity::ThrustMax),
    ] {
        if let Some(l) = limit(q) {
            thrust.push(bound(label, l, span));
        }
    }
    let thrust = stacked(
        "plan-thrust",
        "Thrust along the plan, and its bounds",
        t_end,
        vec![row("f [N]", thrust)],
    )?;

    let orient = vec![1.0; n];
    let mut tilt = vec![Line {
        label: "tilt".into(),
        color: BLUE_LINE,
        points: values(samples, |s| Quantity::Tilt.value(s, &orient).to_degrees()),
    }];
    if let Some(l) = limit(Quantity::Tilt) {
        tilt.push(bound("tilt_max", l.to_degrees(), span));
    }
    let mut omega = vec![Line {
        label: "|Omega|".into(),
        color: RED_LINE,
        points: values(samples, |s| Quantity::Omega.value(s, &orient)),
    }];
    if let Some(l) = limit(Quantity::Omega) {
        omega.push(bound("omega_max", l, span));
    }
    let attitude = stacked(
        "plan-attitude",
        "Tilt of b3 from e3 and |Omega| along the plan, and their limits",
        t_end,
        vec![row("tilt [deg]", tilt), row("|Omega| [rad/s]", omega)],
    )?;

    Ok(vec![
        ("plan-path.svg", path(p, samples)?),
        ("plan-tensions.svg", tensions),
        ("plan-thrust.svg", thrust),
        ("plan-attitude.svg", attitude),
    ])
}

/// The payload path, top view (`x`-`y`) and side view (`x` against the height `-z`, `e3`
/// down), the waypoints as red circles.
fn path(p: &Planned, samples: &[(f64, Option<Sample>)]) -> Result<String, FigureError> {
    let name = "plan-path";
    let err = fig_err(name);
    let plan = p.waypoints.plan_ref();
    let curve: Vec<[f64; 3]> = samples
        .iter()
        .map(|(t, _)| plan.payload_jets(*t, 0)[0])
        .collect();
    let marks: Vec<[f64; 3]> = p
        .waypoints
        .problem()
        .waypoints
        .iter()
        .map(|w| w.position)
        .collect();
    type View = fn(&[f64; 3]) -> (f64, f64);
    let views: [(&str, &str, &str, View); 2] = [
        ("top view", "x [m]", "y [m]", |q| (q[0], q[1])),
        ("side view", "x [m]", "height -z [m]", |q| (q[0], -q[2])),
    ];
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, 2 * ROW + 120)).into_drawing_area();
        root.fill(&WHITE).map_err(&err)?;
        let root = root
            .titled(
                "Planned payload path x_n(t), waypoints in red",
                ("sans-serif", 20),
            )
            .map_err(&err)?;
        let areas = root.split_evenly((1, 2));
        for (area, (title, xl, yl, view)) in areas.iter().zip(views) {
            let line: Vec<(f64, f64)> = curve.iter().map(view).collect();
            let dots: Vec<(f64, f64)> = marks.iter().map(view).collect();
            let all = line.iter().chain(&dots).copied();
            let Some(mut chart) = view_chart(area, title, xl, yl, all, &err)? else {
                continue;
            };
            chart
                .draw_series(LineSeries::new(line, BLUE_LINE.stroke_width(2)))
                .map_err(&err)?;
            chart
                .draw_series(
                    dots.into_iter()
                        .map(|q| Circle::new(q, 5, RED_LINE.filled())),
                )
                .map_err(&err)?;
        }
        root.present().map_err(&err)?;
    }
    Ok(svg)
}
