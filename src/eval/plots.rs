//! The evaluation's figures, like the paper's: RMSOE per run (the deviation figures) and early
//! and late trajectories over the desired path (the trajectory figures). PNG through plotters,
//! drawn into a buffer and written with `image`.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::planning::Direction;
use crate::runs::RunRecord;

const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
const SIZE: (u32, u32) = (900, 560);

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bundled font is a valid TrueType file; a failure here is a broken build.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// A figure that could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("drawing the plot: {0}")]
    Draw(String),
    #[error("writing {}: {source}", path.display())]
    Write {
        path: std::path::PathBuf,
        source: image::ImageError,
    },
}

/// Draws a white `SIZE` picture with `draw` and writes it to `path` as PNG.
pub(crate) fn png(
    path: &Path,
    draw: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<(), PlotError>,
) -> Result<(), PlotError> {
    register_font();
    let mut buffer = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        draw(&root)?;
        root.present().map_err(plot_error)?;
    }
    image::RgbImage::from_raw(SIZE.0, SIZE.1, buffer)
        .ok_or_else(|| PlotError::Draw("the buffer is not of the image's size".into()))?
        .save(path)
        .map_err(|source| PlotError::Write {
            path: path.to_path_buf(),
            source,
        })
}

/// The chart of every figure here: metres or seconds against metres or runs, as f64.
pub(crate) type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The series' legend in a framed box at `position`.
pub(crate) fn legend<'a>(
    chart: &mut Chart<'a, 'a>,
    position: SeriesLabelPosition,
    font_px: u32,
) -> Result<(), PlotError> {
    chart
        .configure_series_labels()
        .position(position)
        .border_style(BLACK)
        .background_style(WHITE.mix(0.9))
        .label_font(("sans-serif", font_px))
        .draw()
        .map_err(plot_error)
}

pub(crate) fn plot_error<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError::Draw(format!("{e:?}"))
}

/// RMSOE of every run (finished runs as dots, the others as crosses at their RMSOE so far),
/// with a reference level (the PID's, say) as a dashed line.
pub fn learning_curve(
    path: &Path,
    title: &str,
    runs: &[RunRecord],
    reference: Option<(&str, f64)>,
) -> Result<(), PlotError> {
    png(path, |root| {
        // The scale follows the bulk of the runs; a few failed ones are drawn at the top edge.
        let mut values: Vec<f64> = runs
            .iter()
            .map(|r| r.score.rmsoe_mm)
            .filter(|v| v.is_finite())
            .collect();
        values.sort_by(f64::total_cmp);
        let bulk = values.get(values.len() * 95 / 100).copied().unwrap_or(1.0);
        let highest = values.last().copied().unwrap_or(1.0);
        let top = if highest <= 4.0 * bulk {
            highest * 1.05
        } else {
            bulk * 1.5
        };
        let top = top.max(reference.map_or(0.0, |r| r.1 * 1.5)).max(1.0);
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(0.5..(runs.len().max(1) as f64 + 0.5), 0.0..top)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc("run")
            .y_desc("RMSOE (mm)")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.1}"))
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(plot_error)?;
        let point = |k: usize, r: &RunRecord| ((k + 1) as f64, r.score.rmsoe_mm.min(top));
        let finished = runs
            .iter()
            .enumerate()
            .filter(|(_, r)| r.score.outcome == crate::runs::Outcome::Finished);
        chart
            .draw_series(finished.map(|(k, r)| Circle::new(point(k, r), 3, BLUE.filled())))
            .map_err(plot_error)?
            .label("finished")
            .legend(|(x, y)| Circle::new((x, y), 3, BLUE.filled()));
        let failed: Vec<_> = runs
            .iter()
            .enumerate()
            .filter(|(_, r)| r.score.outcome != crate::runs::Outcome::Finished)
            .filter(|(_, r)| r.score.rmsoe_mm.is_finite())
            .collect();
        if !failed.is_empty() {
            chart
                .draw_series(
                    failed
                        .iter()
                        .map(|(k, r)| Cross::new(point(*k, r), 4, RED.stroke_width(2))),
                )
                .map_err(plot_error)?
                .label("not finished")
                .legend(|(x, y)| Cross::new((x, y), 4, RED.stroke_width(2)));
        }
        if let Some((name, level)) = reference {
            let n = runs.len().max(1) as f64;
            chart
                .draw_series(DashedLineSeries::new(
                    [(0.5, level), (n + 0.5, level)],
                    8,
                    5,
                    BLACK.stroke_width(2),
                ))
                .map_err(plot_error)?
                .label(format!("{name} ({level:.2} mm)"))
                .legend(|(x, y)| PathElement::new([(x - 10, y), (x + 10, y)], BLACK));
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight, 15)?;
        Ok(())
    })
}

/// The desired path, and the ball's trajectory in `early` and `late` runs (1-based run
/// numbers), forward and reverse in two colours, on the playing surface (`surface` in metres).
pub fn trajectories(
    path: &Path,
    title: &str,
    desired: &[[f64; 2]],
    surface: [f64; 2],
    runs: &[RunRecord],
    early: std::ops::RangeInclusive<usize>,
    late: std::ops::RangeInclusive<usize>,
) -> Result<(), PlotError> {
    png(path, |root| {
        let panels = root.split_evenly((1, 2));
        for (panel, (name, range)) in panels.iter().zip([("early", early), ("late", late)]) {
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("{title}: {name} runs {}–{}", range.start(), range.end()),
                    ("sans-serif", 17),
                )
                .margin(10)
                .x_label_area_size(34)
                .y_label_area_size(44)
                .build_cartesian_2d(0.0..surface[0] * 1e3, 0.0..surface[1] * 1e3)
                .map_err(plot_error)?;
            chart
                .configure_mesh()
                .x_desc("x (mm)")
                .y_desc("y (mm)")
                .x_label_formatter(&|v| format!("{v:.0}"))
                .y_label_formatter(&|v| format!("{v:.0}"))
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(plot_error)?;
            let forward = RGBColor(0, 90, 200);
            let reverse = RGBColor(220, 90, 0);
            let mut labelled = [false; 2];
            for k in range.clone() {
                let Some(run) = runs.get(k.wrapping_sub(1)) else {
                    continue;
                };
                let (colour, slot, label) = match run.direction {
                    Direction::Forward => (forward, 0, "forward"),
                    Direction::Reverse => (reverse, 1, "reverse"),
                };
                let series = chart
                    .draw_series(LineSeries::new(
                        run.trajectory
                            .iter()
                            .map(|p| (p[0] as f64 * 1e3, p[1] as f64 * 1e3)),
                        colour.mix(0.8).stroke_width(2),
                    ))
                    .map_err(plot_error)?;
                if !labelled[slot] {
                    labelled[slot] = true;
                    series
                        .label(label)
                        .legend(move |(x, y)| PathElement::new([(x - 10, y), (x + 10, y)], colour));
                }
            }
            chart
                .draw_series(LineSeries::new(
                    desired.iter().map(|p| (p[0] * 1e3, p[1] * 1e3)),
                    BLACK.stroke_width(1),
                ))
                .map_err(plot_error)?
                .label("desired path")
                .legend(|(x, y)| PathElement::new([(x - 10, y), (x + 10, y)], BLACK));
            legend(&mut chart, SeriesLabelPosition::UpperLeft, 13)?;
        }
        Ok(())
    })
}

/// The two figures of one evaluation in `out`: `learning_curve.png` (against the PID's level
/// `pid`, when known) and `trajectories.png` (the first runs and the last).
pub fn evaluation_figures(
    out: &Path,
    title: &str,
    result: &super::Evaluation,
    pid: Option<f64>,
) -> Result<(), PlotError> {
    learning_curve(
        &out.join("learning_curve.png"),
        title,
        &result.runs,
        pid.map(|level| ("PID, last 30 runs", level)),
    )?;
    let n = result.runs.len();
    let early = 1..=n.min(4);
    let late = n.saturating_sub(3).max(1)..=n;
    trajectories(
        &out.join("trajectories.png"),
        title,
        &result.level.path,
        [result.level.surface[0], result.level.surface[1]],
        &result.runs,
        early,
        late,
    )
}
