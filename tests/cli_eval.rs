//! `labyrinth eval` on a shortened protocol.

mod common;

/// `eval --scenario 1 --controller pid --runs 6` on `board`, in `out`: its output and the mean
/// RMSOE of its summary line.
fn eval_pid(board: &str, out: &str) -> (String, f64) {
    let text = common::labyrinth_ok([
        "eval",
        "--scenario",
        "1",
        "--controller",
        "pid",
        "--runs",
        "6",
        "--board",
        board,
        "--out",
        out,
    ]);
    let last = text.lines().last().unwrap();
    assert!(
        last.starts_with("RMSOE runs 1-6: ") && last.contains("mm, finished 6/6; all 6 runs "),
        "{last}"
    );
    let mean: f64 = last["RMSOE runs 1-6: ".len()..]
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap();
    (text, mean)
}

#[test]
fn eval_writes_runs_and_summarises_the_last_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().to_str().expect("a UTF-8 temp path").to_string();
    let (text, mean) = eval_pid("ideal", &out_dir);
    // The protocol it plays by comes first; the estimator is identified on the board next, and
    // says so before the runs.
    let mut lines = text.lines();
    assert!(
        lines
            .next()
            .unwrap()
            .starts_with("protocol: built-in protocols/paper.ron (blake3 "),
        "{text}"
    );
    assert!(
        lines
            .next()
            .unwrap()
            .starts_with("estimator: identified (a="),
        "{text}"
    );
    // The README: on the ideal board the PID follows flat-sine at about 1.6 mm.
    assert!(mean > 1.0 && mean < 2.0, "{text}");
    // The realistic board (the default) is harder for it (measured 1.92 against 1.63 mm; the
    // PID's lag integral took 0.1 mm off the realistic board's, which a margin of 0.3 missed).
    let real = tempfile::tempdir().unwrap();
    let (_, realistic) = eval_pid("realistic", real.path().to_str().unwrap());
    assert!(
        realistic > mean + 0.2,
        "realistic {realistic} mm vs ideal {mean} mm"
    );
    let csv = std::fs::read_to_string(dir.path().join("runs.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7);
    assert!(csv.starts_with(
        "run,direction,rmsoe_mm,finished,duration_s,learner_share,receptive_fields\n1,Forward,"
    ));
    for figure in ["learning_curve.png", "trajectories.png"] {
        let img = image::open(dir.path().join(figure)).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (900, 560), "{figure}");
        // Something is drawn: the blue of the runs (dots or forward trajectories).
        let blue = img.pixels().filter(|p| p[2] > 150 && p[0] < 80).count();
        assert!(blue > 200, "{figure}: {blue} blue pixels");
    }
}

#[test]
fn eval_plays_by_the_protocol_file_it_is_given() {
    // The built-in protocol with the PID's command limited to nothing: the plate stays level,
    // the ball never reaches the far end, every run times out.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("protocols/paper.ron").unwrap();
    let level = text.replacen("kp: 4.0,", "kp: 0.0,", 1).replacen(
        "        limit: 0.12,\n    ),\n    // The paper's PID",
        "        limit: 0.0,\n    ),\n    // The paper's PID",
        1,
    );
    assert!(
        level.contains("limit: 0.0,"),
        "the PID's limit is in the file"
    );
    let path = dir.path().join("level.ron");
    std::fs::write(&path, &level).unwrap();
    let run = |protocol: Option<&std::path::Path>, out: &str| {
        let out = dir.path().join(out);
        let mut args = vec![
            "eval",
            "--scenario",
            "1",
            "--controller",
            "pid",
            "--runs",
            "3",
            "--board",
            "ideal",
        ]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
        if let Some(p) = protocol {
            args.extend(["--protocol".into(), p.to_str().unwrap().into()]);
        }
        args.extend(["--out".into(), out.to_str().unwrap().into()]);
        common::labyrinth_ok(args)
    };
    let built_in = run(None, "built_in");
    assert_eq!(finished(&built_in), 3, "{built_in}");
    let levelled = run(Some(&path), "level");
    assert!(
        levelled.starts_with(&format!("protocol: {} (blake3 ", path.display())),
        "{levelled}"
    );
    assert_eq!(finished(&levelled), 0, "{levelled}");
    let hash = |t: &str| {
        t.lines()
            .next()
            .unwrap()
            .rsplit(' ')
            .next()
            .unwrap()
            .to_string()
    };
    assert_ne!(hash(&built_in), hash(&levelled));
}

/// The number of runs that finished, from the summary line.
fn finished(text: &str) -> usize {
    let last = text.lines().last().unwrap();
    let tail = last.rsplit("finished ").next().unwrap();
    tail.split('/').next().unwrap().parse().unwrap()
}

#[test]
fn a_saved_learner_is_loaded_by_train_and_refused_for_another_mapping() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().to_str().unwrap().to_string();
    let model = dir.path().join("lwpr2.ron");
    let model = model.to_str().unwrap();
    common::labyrinth_ok([
        "eval",
        "--scenario",
        "1",
        "--controller",
        "lwpr2",
        "--runs",
        "3",
        "--out",
        out_dir.as_str(),
        "--save-model",
        model,
    ]);
    // The loaded learner acts from the first run on.
    let text = common::labyrinth_ok([
        "train",
        "--controller",
        "lwpr2",
        "--runs",
        "1",
        "--load-model",
        model,
    ]);
    let share: f64 = text
        .lines()
        .nth(1)
        .unwrap()
        .rsplit(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(share > 0.3, "{text}");
    let wrong = common::labyrinth_fails([
        "train",
        "--controller",
        "lwpr4",
        "--runs",
        "1",
        "--load-model",
        model,
    ]);
    let err = wrong;
    assert!(err.contains("Lwpr2") && err.contains("lwpr2.ron"), "{err}");
}

#[test]
fn the_reversal_aware_teacher_finishes_2b() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().to_str().unwrap().to_string();
    let text = common::labyrinth_ok([
        "eval",
        "--scenario",
        "2b",
        "--controller",
        "pid",
        "--teacher",
        "reversal-aware",
        "--teacher-runs",
        "4",
        "--runs",
        "4",
        "--out",
        out_dir.as_str(),
    ]);
    assert!(finished(&text) >= 3, "{text}");
}

/// Runs 21–26 of 2b after 20 of the teacher's, finished of 6, by the LQR with `flags`.
fn lqr_after_the_teacher_in_2b(flags: &[&str]) -> usize {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec!["eval", "--scenario", "2b", "--controller", "lqr"];
    args.extend_from_slice(flags);
    args.extend(["--runs", "26", "--teacher-runs", "20", "--out"]);
    args.push(dir.path().to_str().unwrap());
    common::labyrinth_ok(args);
    let csv = std::fs::read_to_string(dir.path().join("runs.csv")).unwrap();
    common::finished_runs(&csv)[20..]
        .iter()
        .filter(|f| **f)
        .count()
}

/// Sign-blind, the LQR cannot finish 2b once the teacher stops; following the estimator's
/// sign map, which the teacher's runs have filled, it finishes some (measured: 0 and 4 of 6).
#[test]
fn the_lqr_following_the_sign_map_finishes_2b() {
    assert_eq!(lqr_after_the_teacher_in_2b(&[]), 0);
    assert!(lqr_after_the_teacher_in_2b(&["--follow-sign-map"]) >= 3);
}

/// A learner saved following the map plays following it: asked to play sign-blind, it is
/// refused with what to give.
#[test]
fn a_learner_plays_with_the_signs_it_learned_with() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("lwpr2.ron");
    let play = |flags: &[&str], save: bool| {
        let mut args = vec![
            "eval",
            "--scenario",
            "1",
            "--controller",
            "lwpr2",
            "--runs",
            "1",
            "--board",
            "ideal",
            "--out",
            dir.path().to_str().unwrap(),
        ];
        args.extend_from_slice(flags);
        let flag = if save { "--save-model" } else { "--load-model" };
        args.extend([flag, model.to_str().unwrap()]);
        args.into_iter().map(String::from).collect::<Vec<_>>()
    };
    common::labyrinth_ok(play(&["--follow-sign-map"], true));
    let err = common::labyrinth_fails(play(&[], false));
    assert!(
        err.contains("following the estimator's sign map") && err.contains("--follow-sign-map"),
        "{err}"
    );
    common::labyrinth_ok(play(&["--follow-sign-map"], false));
}

/// The paper's PID plays the sine path alone, by the protocol's gains.
#[test]
fn the_papers_pid_follows_the_sine_path() {
    let dir = tempfile::tempdir().unwrap();
    let text = common::labyrinth_ok([
        "eval",
        "--scenario",
        "1",
        "--controller",
        "pid-paper",
        "--runs",
        "2",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(finished(&text), 2, "{text}");
}

#[test]
fn the_reversal_breaks_the_pid() {
    // Scenario 2b without its teacher: the PID pushes the wrong way in the bottom half and
    // cannot finish.
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().to_str().expect("a UTF-8 temp path").to_string();
    let text = common::labyrinth_ok([
        "eval",
        "--scenario",
        "2b",
        "--controller",
        "pid",
        "--teacher",
        "none",
        "--runs",
        "2",
        "--out",
        out_dir.as_str(),
    ]);
    assert_eq!(finished(&text), 0, "{text}");
}

#[test]
fn eval_runs_on_the_vision_pipeline() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().to_str().unwrap().to_string();
    let text = common::labyrinth_ok([
        "eval",
        "--scenario",
        "1",
        "--controller",
        "pid",
        "--sensing",
        "vision",
        "--runs",
        "1",
        "--out",
        out_dir.as_str(),
    ]);
    assert_eq!(finished(&text), 1, "{text}");
}

#[test]
fn a_table_over_seeds_pools_them_and_lists_each_in_its_csv() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap().to_string();
    let text = common::labyrinth_ok([
        "eval", "--table", "--runs", "2", "--seeds", "4-5", "--board", "ideal", "--out", &out,
    ]);
    // A line per scenario and seed, saying how its board was identified (flat-sine, its 2a,
    // 2b and drawn copies, flat-maze-path).
    for seed in ["seed 4", "seed 5"] {
        assert_eq!(
            text.lines()
                .filter(|l| l.contains(seed) && l.contains("estimator: identified"))
                .count(),
            5,
            "{text}"
        );
    }
    // The Markdown pools both seeds: each cell counts 2 × 2 late runs.
    let rows: Vec<&str> = text.lines().filter(|l| l.starts_with("| 1 |")).collect();
    assert_eq!(rows.len(), 1, "{text}");
    // The paper's PID, ours, the LQR, and the learners said with the PID they learned from.
    assert!(
        text.contains(
            "| scenario | paper PID | PID | LQR | LWPR-2 (from paper PID) | LWPR-4 (from paper PID) |"
        ),
        "{text}"
    );
    assert_eq!(rows[0].matches("/4").count(), 5, "{}", rows[0]);
    let csv = std::fs::read_to_string(dir.path().join("table.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "scenario,controller,seed,rmsoe_mean_mm,rmsoe_sd_mm,finished,of,rmsoe_all_mean_mm,teacher"
    );
    assert_eq!(lines.len(), 1 + 7 * 5 * 2);
    assert!(
        lines[1].starts_with("1,PidPaper,4,")
            && lines[2].starts_with("1,PidPaper,5,")
            && lines[3].starts_with("1,Pid,4,"),
        "{csv}"
    );
    assert!(dir.path().join("runs_1_pid_seed5.csv").exists());
    // No camera, no camera error.
    assert!(!dir.path().join("camera_error.csv").exists());
    assert!(!text.contains("camera error"), "{text}");
}

/// With vision sensing, the table keeps each cell's camera error against the ball the camera
/// drew, and pools them on one line.
#[test]
fn a_table_through_the_camera_reports_the_cameras_error_per_cell() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap().to_string();
    let text = common::labyrinth_ok([
        "eval",
        "--table",
        "--runs",
        "1",
        "--seeds",
        "3",
        "--board",
        "ideal",
        "--sensing",
        "vision",
        "--out",
        &out,
    ]);
    let pooled = text
        .lines()
        .find(|l| l.starts_with("35 cells pooled: camera error"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(pooled.contains(" 0 false"), "{pooled}");
    let csv = std::fs::read_to_string(dir.path().join("camera_error.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "scenario,controller,seed,frames,detected,false,bias_x_mm,bias_y_mm,sd_x_mm,sd_y_mm,\
         rms_x_mm,rms_y_mm"
    );
    assert_eq!(lines.len(), 1 + 7 * 5, "{csv}");
    for row in &lines[1..] {
        let v: Vec<&str> = row.split(',').collect();
        let number = |k: usize| v[k].parse::<f64>().unwrap();
        let (frames, detected, false_ones) = (number(3), number(4), number(5));
        // Every cell saw the ball, found it nearly always, never elsewhere, to sub-millimetre.
        assert!(frames > 100.0 && detected >= 0.99 * frames, "{row}");
        assert_eq!(false_ones, 0.0, "{row}");
        assert!(
            (10..12).all(|k| number(k) > 0.0 && number(k) < 0.5),
            "{row}"
        );
    }
    assert!(lines[1].starts_with("1,PidPaper,3,") && lines[35].starts_with("drawn,Lwpr4,3,"));
}

#[test]
fn one_scenario_over_seeds_writes_each_seed_and_pools_the_late_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap().to_string();
    let text = common::labyrinth_ok([
        "eval",
        "--scenario",
        "1",
        "--controller",
        "pid",
        "--runs",
        "2",
        "--seeds",
        "4,5",
        "--board",
        "ideal",
        "--out",
        &out,
    ]);
    for seed in ["4", "5"] {
        assert!(text.contains(&format!("seed {seed}:")), "{text}");
        assert!(
            dir.path().join(format!("seed{seed}/runs.csv")).is_file(),
            "{text}"
        );
    }
    let pooled = text
        .lines()
        .find(|l| l.starts_with("RMSOE runs 1-2 over seeds 4,5:"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(pooled.contains("finished 4/4; all 4 runs "), "{pooled}");
    // One file for several boards would be ambiguous.
    let refused = common::labyrinth_fails([
        "eval",
        "--scenario",
        "1",
        "--controller",
        "lwpr2",
        "--runs",
        "2",
        "--seeds",
        "4,5",
        "--save-model",
        "x.ron",
        "--out",
        &out,
    ]);
    assert!(
        refused.contains("--save-model is for one seed"),
        "{refused}"
    );
}

/// The files of a folder, by name.
fn files(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let path = e.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&path).unwrap())
        })
        .collect();
    files.sort();
    files
}

/// A table's plan played cell by cell in two folders (as two machines would) and merged is the
/// table `--table` writes, byte for byte; a folder alone is refused, its missing cells named.
#[test]
fn cells_played_apart_and_merged_are_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let setting = ["--runs", "1", "--seeds", "5,4", "--board", "ideal"];
    let table = common::labyrinth_ok(
        ["eval", "--table", "--out", &path("table")]
            .iter()
            .chain(&setting),
    );
    common::labyrinth_ok(
        ["eval", "--table", "--plan", &path("plan.txt")]
            .iter()
            .chain(&setting),
    );
    let plan = std::fs::read_to_string(path("plan.txt")).unwrap();
    let lines: Vec<&str> = plan.lines().collect();
    assert_eq!(lines.len(), 7 * 5 * 2, "{plan}");
    let halves = [path("machine_a"), path("machine_b")];
    std::thread::scope(|scope| {
        for (k, out) in halves.iter().enumerate() {
            let lines = &lines;
            scope.spawn(move || {
                for line in lines.iter().skip(k).step_by(2) {
                    common::labyrinth_ok(["eval", "--cell", line, "--out", out]);
                }
            });
        }
    });
    let merged = common::labyrinth_ok([
        "eval",
        "--merge",
        &halves[0],
        &halves[1],
        "--out",
        &path("merged"),
    ]);
    let (a, b) = (
        files(&dir.path().join("table")),
        files(&dir.path().join("merged")),
    );
    assert_eq!(
        a.len(),
        1 + 70,
        "{:?}",
        a.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((name_a, bytes_a), (name_b, bytes_b)) in a.iter().zip(&b) {
        assert_eq!(name_a, name_b);
        assert!(bytes_a == bytes_b, "{name_a} differs");
    }
    assert_eq!(a.len(), b.len());
    // The same protocol, identification lines and Markdown, after the line that says what was
    // merged (the table's first says the commit it was played at).
    assert!(merged.starts_with("merged 70 cells played with `--runs 1 --board ideal"));
    assert!(table.starts_with("commit: "), "{table}");
    assert_eq!(
        merged.split_once('\n').unwrap().1,
        table.split_once('\n').unwrap().1,
        "{merged}"
    );
    let alone = common::labyrinth_fails(["eval", "--merge", &halves[0], "--out", &path("x")]);
    assert!(
        alone.contains("35 of the table's 70 cells have no file")
            && alone.contains("scenario 3 LWPR-4 seed 4")
            && !alone.contains("seed 5"),
        "{alone}"
    );
}
