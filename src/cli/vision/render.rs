//! `labyrinth vision render`: frames of a wandering run drawn by the synthetic camera or the
//! game's 3D scene, or checkerboard views for calibrating the camera.

use std::path::Path;
use std::process::ExitCode;

use anyhow::Context;
use labyrinth::camera::SyntheticConfig;
use labyrinth::camera::checkerboard::{Checkerboard, render_views};
use labyrinth::camera::scene::RenderedScene;
use labyrinth::level::find_level;
use labyrinth::sim::wander::render_folder;

pub(super) fn render(
    level_name: &str,
    (frames, seed): (usize, u64),
    board: &super::super::board::BoardArgs,
    webcam: Option<labyrinth::camera::WebcamPreset>,
    out: &Path,
) -> anyhow::Result<ExitCode> {
    let level = find_level(level_name)?;
    let exposure_s = board.sensing(seed).exposure_s;
    render_folder(
        &level,
        (board.sim(seed, &level), exposure_s, webcam),
        seed,
        frames,
        out,
    )?;
    let camera = webcam.map_or("the plain synthetic camera", |w| w.name());
    println!(
        "wrote {frames} frames ({camera}), truth.csv and camera.ron to {}",
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

#[cfg(feature = "render")]
pub(super) fn render_bevy(
    level_name: &str,
    frames: usize,
    seed: u64,
    board: &super::super::board::BoardArgs,
    out: &Path,
) -> anyhow::Result<ExitCode> {
    use labyrinth::camera::{CameraPose, Intrinsics};
    use labyrinth::game::webcam_render::{WebcamRenderOptions, run};
    use labyrinth::sim::BoardSim;
    use labyrinth::sim::wander::Wander;
    let level = find_level(level_name)?;
    super::super::require_display("--renderer bevy", Some("--renderer synthetic"))?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let sim = BoardSim::new(&level, board.sim(seed, &level))?;
    let fps = 50.0;
    // The 3D scene is drawn at an instant: no exposure blur, so none in the truth either.
    let wander = Wander::new(sim, seed, fps, 0.0);
    let camera = SyntheticConfig {
        intrinsics: Intrinsics::default(),
        pose: CameraPose::default(),
        noise: 0.0,
        shake: 0.0,
        vignette: 0.0,
        seed,
        ..SyntheticConfig::default()
    };
    run(WebcamRenderOptions {
        level: level.clone(),
        run: wander,
        frames,
        out: out.to_path_buf(),
        intrinsics: camera.intrinsics,
        pose: camera.pose,
    })?;
    write_scene(out, &level.name, &camera, fps)?;
    println!(
        "wrote {frames} frames of the 3D scene, truth.csv and camera.ron to {}",
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

#[cfg(not(feature = "render"))]
pub(super) fn render_bevy(
    _: &str,
    _: usize,
    _: u64,
    _: &super::super::board::BoardArgs,
    _: &Path,
) -> anyhow::Result<ExitCode> {
    anyhow::bail!("built without the `render` feature: only the synthetic renderer works")
}

pub(super) fn render_checkerboard(
    level: &str,
    frames: usize,
    seed: u64,
    out: &Path,
) -> anyhow::Result<ExitCode> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let config = SyntheticConfig {
        seed,
        ..SyntheticConfig::default()
    };
    let views = render_views(&config, &Checkerboard::default(), frames);
    for (k, frame) in views.iter().enumerate() {
        frame.save_png(&out.join(format!("checker_{k:03}.png")))?;
    }
    write_scene(out, level, &config, 50.0)?;
    println!(
        "wrote {} checkerboard views (9 x 7 squares of 20 mm) and camera.ron to {}",
        views.len(),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn write_scene(out: &Path, level: &str, camera: &SyntheticConfig, fps: f64) -> anyhow::Result<()> {
    let scene = RenderedScene {
        level: level.to_string(),
        camera: *camera,
        fps,
    };
    Ok(scene.write(out)?)
}
