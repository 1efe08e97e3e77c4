//! Figures of a race (`labyrinth race --out DIR`): the time of every run (finished runs as dots,
//! falls as crosses at the time they fell), and the best run's path over the board with its
//! walls and holes.

use std::path::Path;

use plotters::prelude::*;

use super::plots::{PlotError, legend, plot_error, png};
use crate::level::Level;
use crate::runs::{Outcome, RunRecord};

/// Seconds per run: finished runs as dots, the others as crosses.
pub fn race_times(path: &Path, title: &str, runs: &[RunRecord]) -> Result<(), PlotError> {
    png(path, |root| {
        let top = runs.iter().map(|r| r.score.duration_s).fold(1.0, f64::max) * 1.05;
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(0.0..(runs.len().max(1) as f64 + 1.0), 0.0..top)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc("run")
            .y_desc("time (s)")
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(plot_error)?;
        let finished = |r: &RunRecord| r.score.outcome == Outcome::Finished;
        let point = |(k, r): (usize, &RunRecord)| ((k + 1) as f64, r.score.duration_s);
        chart
            .draw_series(
                runs.iter()
                    .enumerate()
                    .filter(|(_, r)| finished(r))
                    .map(point)
                    .map(|p| Circle::new(p, 3, RGBColor(0, 90, 200).filled())),
            )
            .map_err(plot_error)?
            .label("finished")
            .legend(|(x, y)| Circle::new((x, y), 3, RGBColor(0, 90, 200).filled()));
        chart
            .draw_series(
                runs.iter()
                    .enumerate()
                    .filter(|(_, r)| !finished(r))
                    .map(point)
                    .map(|p| Cross::new(p, 4, RGBColor(200, 40, 40))),
            )
            .map_err(plot_error)?
            .label("fell / timed out")
            .legend(|(x, y)| Cross::new((x, y), 4, RGBColor(200, 40, 40)));
        legend(&mut chart, SeriesLabelPosition::UpperRight, 13)?;
        Ok(())
    })
}

/// One run's measured path over the board: walls, holes, the route the planner followed and
/// the ball.
pub fn run_over_board(
    path: &Path,
    title: &str,
    level: &Level,
    route: &[[f64; 2]],
    run: &RunRecord,
) -> Result<(), PlotError> {
    png(path, |root| {
        let mm = |p: [f64; 2]| (p[0] * 1e3, p[1] * 1e3);
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(0.0..level.surface[0] * 1e3, 0.0..level.surface[1] * 1e3)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc("x (mm)")
            .y_desc("y (mm)")
            .disable_mesh()
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(plot_error)?;
        let wood = RGBColor(110, 75, 45);
        for wall in &level.walls {
            chart
                .draw_series(LineSeries::new(
                    [mm(wall.from), mm(wall.to)],
                    wood.stroke_width(3),
                ))
                .map_err(plot_error)?;
        }
        // Holes as rings, their radius in pixels from the chart's scale.
        let px_per_mm = {
            let (a, b) = (
                chart.backend_coord(&(0.0, 0.0)),
                chart.backend_coord(&(100.0, 0.0)),
            );
            (b.0 - a.0) as f64 / 100.0
        };
        chart
            .draw_series(level.holes.iter().map(|h| {
                let r = (h.radius * 1e3 * px_per_mm).round() as i32;
                Circle::new(mm(h.centre), r, BLACK.filled())
            }))
            .map_err(plot_error)?;
        chart
            .draw_series(LineSeries::new(
                route.iter().map(|p| mm(*p)),
                RGBColor(120, 120, 120).stroke_width(1),
            ))
            .map_err(plot_error)?
            .label("desired path")
            .legend(|(x, y)| PathElement::new([(x - 10, y), (x + 10, y)], RGBColor(120, 120, 120)));
        let blue = RGBColor(0, 90, 200);
        chart
            .draw_series(LineSeries::new(
                run.trajectory
                    .iter()
                    .map(|p| (p[0] as f64 * 1e3, p[1] as f64 * 1e3)),
                blue.stroke_width(2),
            ))
            .map_err(plot_error)?
            .label("ball (measured)")
            .legend(move |(x, y)| PathElement::new([(x - 10, y), (x + 10, y)], blue));
        legend(&mut chart, SeriesLabelPosition::UpperLeft, 13)?;
        Ok(())
    })
}
