//! The tests of `figures` (`cli/src/figures.rs`), through its public API.

use nalgebra::Vector3;
use plotters::prelude::*;
use quadcable_cli::figures::*;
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

/// Every figure ends, whatever the numbers: huge, infinite, NaN and constant series are
/// drawn (clipped, left out, or on a linear axis), not looped over.
#[test]
fn every_figure_is_drawn_whatever_the_numbers() {
    let (s, runs) = simulate("lissajous-n5", 0.05);
    for bad in [1e300, f64::INFINITY, f64::NAN, f64::MAX, -1e308, 0.0] {
        let mut tr = runs.primary.clone();
        for (k, r) in tr.records.iter_mut().enumerate() {
            if k % 2 == 0 {
                r.state.x = Vector3::new(bad, -bad, bad);
                r.state.omega_body = Vector3::new(bad, 0.0, 0.0);
                r.x_d = Vector3::repeat(bad);
                r.payload = Vector3::repeat(bad);
                r.payload_ref = Some(Vector3::repeat(-bad));
                r.payload_error = Some(bad);
                r.tension = vec![bad; r.tension.len()];
                r.command.f = bad;
                r.state.q[0] = Vector3::new(bad, 0.0, 1.0);
            }
        }
        let pair = [("tracking", &tr), ("proposed (chasing)", &tr)];
        type Draw<'a> = Box<dyn Fn() -> Result<String, FigureError> + 'a>;
        let figures: Vec<(&str, Draw)> = vec![
            ("position", Box::new(|| position(&tr))),
            ("link_errors", Box::new(|| link_errors(&tr))),
            ("angular_velocity", Box::new(|| angular_velocity(&tr))),
            ("force", Box::new(|| force(&tr))),
            ("tensions", Box::new(|| tensions(&tr))),
            ("snapshots", Box::new(|| snapshots(&tr, &s.params.li))),
            ("payload_path", Box::new(|| payload_path(&pair))),
            ("payload_error", Box::new(|| payload_error(&pair))),
            (
                "deflection",
                Box::new(|| deflection_comparison(pair[0], pair[1])),
            ),
        ];
        for (name, draw) in figures {
            assert!(is_svg(&draw().expect("drawn")), "{bad}: {name}");
        }
    }
    assert_eq!(padded(f64::NAN, 1.0, 0.1), (-1.0, 1.0));
    let (lo, hi) = padded(-f64::MAX, f64::MAX, 0.06);
    assert!(lo.is_finite() && hi.is_finite() && hi - lo > 0.0 && (hi - lo).is_finite());
    let (lo, hi) = padded(3.0, 3.0, 0.06);
    assert!(lo < 3.0 && hi > 3.0);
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
    // One colour per run in both figures: the chase is green in each, red is the
    // reference only.
    let hex = |c: RGBColor| format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
    for svg in [&path, &err] {
        assert!(svg.contains(&hex(run_color(0))) && svg.contains(&hex(run_color(1))));
    }
    assert!(path.contains(&hex(RED_LINE)) && !err.contains(&hex(RED_LINE)));
    // A set-point run has no payload reference: the figures have nothing to draw but draw.
    let (_, paper) = simulate("paper-n5", 0.1);
    assert!(is_svg(
        &payload_error(&[("proposed", &paper.primary)]).expect("drawn")
    ));
}
