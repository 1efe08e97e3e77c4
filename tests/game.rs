//! The game window, rendered under Xvfb on Mesa's software Vulkan: a screenshot must show the
//! board. (Needs `xvfb-run`; `.ci/run` installs it.)
#![cfg(feature = "render")]

use std::process::Command;

#[test]
fn a_screenshot_of_brio_easy_shows_the_board() {
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("out.png");
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24"])
        .arg(env!("CARGO_BIN_EXE_labyrinth"))
        .args([
            "play",
            "--level",
            "brio-easy",
            "--frames",
            "120",
            "--size",
            "800x500",
        ])
        .arg("--screenshot")
        .arg(&shot)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("xvfb-run runs (install xvfb)");
    assert!(
        out.status.success(),
        "labyrinth play failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&shot).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (800, 500));
    let n = (img.width() * img.height()) as f64;
    // The plate's light wood: red well above blue, not dark.
    let wood = img
        .pixels()
        .filter(|p| {
            let [r, g, b] = p.0.map(i32::from);
            r > 120 && r - b > 40 && g > b && r >= g
        })
        .count() as f64;
    // Holes: nearly black.
    let dark = img.pixels().filter(|p| p.0.iter().all(|&c| c < 30)).count();
    let mean = img.pixels().map(|p| p.0[1] as f64).sum::<f64>() / n;
    let var = img
        .pixels()
        .map(|p| (p.0[1] as f64 - mean).powi(2))
        .sum::<f64>()
        / n;
    assert!(
        wood / n > 0.12,
        "wood covers {:.1} % of the image",
        100.0 * wood / n
    );
    assert!(dark > 200, "{dark} dark pixels");
    assert!(
        var.sqrt() > 20.0,
        "the image is nearly uniform (σ {:.1})",
        var.sqrt()
    );
}
