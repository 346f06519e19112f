//! The plot of `cargo xtask bench`: median time per call against the number of links `n`
//! (log-log) for the forward dynamics, the batch per state (portable, AVX2, AVX-512), the
//! Jacobians, the finite-difference Jacobians and the reference.
//!
//! `bench-plot ROWS SVG` reads the rows that `cargo xtask bench` collected, one JSON object per
//! line as `cargo xtask bench --json` prints them (`function`, `n`, `median_ns`; other fields
//! are ignored), and writes the SVG to `SVG` (creating its folder). Without any plotted timing
//! it writes nothing and says so. The task runner stays free of plotting crates: it writes the
//! rows and runs this binary (`cargo run --release -p quadcable-bench --bin bench-plot`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use plotters::prelude::*;
use serde::Deserialize;

type Error = Box<dyn std::error::Error>;

/// The plotted series, in drawing (and legend) order, with their colours.
const SERIES: &[(&str, RGBColor)] = &[
    ("forward_dynamics", RGBColor(31, 119, 180)),
    ("forward_dynamics_batch_per_state", RGBColor(23, 190, 207)),
    (
        "forward_dynamics_batch_avx2_per_state",
        RGBColor(148, 103, 189),
    ),
    (
        "forward_dynamics_batch_avx512_per_state",
        RGBColor(140, 86, 75),
    ),
    ("jacobians", RGBColor(214, 39, 40)),
    ("fd_jacobians", RGBColor(255, 127, 14)),
    ("reference_dense", RGBColor(44, 160, 44)),
];

/// What the plot reads of a row of `cargo xtask bench`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
struct Row {
    function: String,
    n: usize,
    median_ns: Option<f64>,
}

/// One plotted series: name, colour, `(n, median ns)` points.
type Line<'a> = (&'a str, RGBColor, Vec<(f64, f64)>);

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [rows, svg] = args.as_slice() else {
        eprintln!("usage: bench-plot ROWS SVG (ROWS: the JSON rows of `cargo xtask bench --json`)");
        return ExitCode::from(2);
    };
    match run(Path::new(rows), &PathBuf::from(svg)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}

fn run(rows_path: &Path, svg_path: &Path) -> Result<(), Error> {
    let text =
        std::fs::read_to_string(rows_path).map_err(|e| format!("{}: {e}", rows_path.display()))?;
    let rows = parse_rows(&text).map_err(|e| format!("{}: {e}", rows_path.display()))?;
    match render(&rows)? {
        Some(svg) => {
            if let Some(dir) = svg_path.parent() {
                std::fs::create_dir_all(dir)?;
            }
            std::fs::write(svg_path, svg).map_err(|e| format!("{}: {e}", svg_path.display()))?;
            eprintln!("wrote {}", svg_path.display());
        }
        None => eprintln!(
            "no timings to plot in {}; {} not written",
            rows_path.display(),
            svg_path.display()
        ),
    }
    Ok(())
}

/// The rows of a JSON-lines text (blank lines skipped).
fn parse_rows(text: &str) -> Result<Vec<Row>, Error> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| serde_json::from_str(l).map_err(|e| format!("line {}: {e}", i + 1).into()))
        .collect()
}

/// The SVG text of the plot, or `None` when no plotted series has a positive timing.
fn render(rows: &[Row]) -> Result<Option<String>, Error> {
    let lines: Vec<Line> = SERIES
        .iter()
        .map(|&(f, c)| (f, c, series(rows, f)))
        .filter(|(_, _, p)| !p.is_empty())
        .collect();
    let all = lines.iter().flat_map(|l| l.2.iter());
    let (lo, hi) = all.fold((f64::INFINITY, 0.0f64), |(lo, hi), p| {
        (lo.min(p.1), hi.max(p.1))
    });
    if lines.is_empty() || !(lo > 0.0 && hi.is_finite()) {
        return Ok(None);
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "quadcable: median time per call against links n",
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((0.9f64..80.0).log_scale(), (lo / 2.0..hi * 2.0).log_scale())
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("links n")
            .y_desc("median time per call")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| fmt_ns(*y))
            .light_line_style(RGBColor(240, 240, 240))
            .max_light_lines(4)
            .draw()
            .map_err(plot_err)?;
        for (name, color, points) in lines {
            chart
                .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))
                .map_err(plot_err)?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
            chart
                .draw_series(
                    points
                        .into_iter()
                        .map(|p| Circle::new(p, 3, color.filled())),
                )
                .map_err(plot_err)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(Some(svg))
}

/// `(n, median ns)` of one function, in row order.
fn series(rows: &[Row], function: &str) -> Vec<(f64, f64)> {
    rows.iter()
        .filter(|r| r.function == function)
        .filter_map(|r| r.median_ns.map(|v| (r.n as f64, v)))
        .collect()
}

/// A duration label, as the table of `cargo xtask bench` prints it (xtask's `fmt_ns`).
fn fmt_ns(x: f64) -> String {
    match x {
        x if x >= 1e9 => format!("{:.2} s", x / 1e9),
        x if x >= 1e6 => format!("{:.2} ms", x / 1e6),
        x if x >= 1e4 => format!("{:.1} us", x / 1e3),
        x if x >= 1e3 => format!("{:.2} us", x / 1e3),
        x => format!("{x:.1} ns"),
    }
}

fn plot_err(e: impl std::fmt::Display) -> String {
    format!("plot: {e}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows of a full run (n = 1 to 64, every plotted series, rows without timings and rows
    /// that are not plotted), and their plot as rendered by the plot code when it lived in
    /// xtask (`xtask/src/bench.rs` before the split): the SVG must stay byte for byte the same.
    const ROWS: &str = include_str!("../../tests/data/plot-rows.jsonl");
    const GOLDEN: &str = include_str!("../../tests/data/time-vs-n.svg");

    #[test]
    fn renders_the_golden_plot() {
        let rows = parse_rows(ROWS).expect("rows parse");
        let svg = render(&rows).expect("renders").expect("has timings");
        assert!(
            svg == GOLDEN,
            "the SVG differs from tests/data/time-vs-n.svg"
        );
    }

    #[test]
    fn the_plot_has_every_series_and_its_axes() {
        let rows = parse_rows(ROWS).expect("rows parse");
        let svg = render(&rows).expect("renders").expect("has timings");
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("width=\"900\" height=\"600\""));
        for text in [
            "quadcable: median time per call against links n",
            "links n",
            "median time per call",
        ] {
            assert!(svg.contains(text), "no `{text}` in the SVG");
        }
        // Each series: its legend entry, its line and legend mark in its colour, one filled
        // circle per plotted point.
        for (name, RGBColor(r, g, b)) in SERIES {
            assert_eq!(
                svg.matches(&format!("\n{name}\n</text>")).count(),
                1,
                "{name}"
            );
            let colour = format!("#{r:02X}{g:02X}{b:02X}");
            let stroke = format!("stroke=\"{colour}\"");
            assert_eq!(svg.matches(&stroke).count(), 2, "{name}: line and legend");
            let circle = format!("r=\"3\" opacity=\"1\" fill=\"{colour}\"");
            let points = series(&rows, name).len();
            assert!(points > 0);
            assert_eq!(svg.matches(&circle).count(), points, "{name}: points");
        }
        // Log axes: the y labels in the table's units, the x labels are link counts.
        for label in [
            "10.0 ns",
            "1.00 us",
            "1.00 ms",
            "\n1\n</text>",
            "\n80\n</text>",
        ] {
            assert!(svg.contains(label), "no `{label}` in the SVG");
        }
    }

    #[test]
    fn reads_rows_and_skips_what_it_does_not_plot() {
        let rows = parse_rows(
            "{\"function\":\"jacobians\",\"n\":5,\"median_ns\":1234.5,\"ops\":null}\n\n\
             {\"function\":\"linearize\",\"n\":5,\"median_ns\":null,\"instructions\":7.0}\n",
        )
        .expect("parses");
        assert_eq!(
            rows,
            vec![
                Row {
                    function: "jacobians".into(),
                    n: 5,
                    median_ns: Some(1234.5)
                },
                Row {
                    function: "linearize".into(),
                    n: 5,
                    median_ns: None
                },
            ]
        );
        assert!(parse_rows("{\"function\":\"x\"}\n").is_err());
    }

    #[test]
    fn no_timings_no_plot() {
        let rows = vec![
            Row {
                function: "forward_dynamics".into(),
                n: 5,
                median_ns: None,
            },
            Row {
                function: "control".into(),
                n: 5,
                median_ns: Some(200.0),
            },
        ];
        assert_eq!(render(&rows).expect("renders"), None);
        assert_eq!(render(&[]).expect("renders"), None);
    }

    #[test]
    fn labels_durations_like_the_table() {
        let got: Vec<String> = [12.34, 1234.0, 12345.0, 2.5e6, 3.25e9]
            .into_iter()
            .map(fmt_ns)
            .collect();
        assert_eq!(got, ["12.3 ns", "1.23 us", "12.3 us", "2.50 ms", "3.25 s"]);
    }
}
