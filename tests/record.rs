//! Recordings: exact round trips, cut and corrupted files, refusal of foreign recordings.

mod common;

use labyrinth::planning::Direction;
use labyrinth::record::{
    Event, Header, Record, RecordingWriter, VERSION, check_compatible, parse_recording,
    read_recording, transitions,
};
use labyrinth::runs::Outcome;
use labyrinth::signals::Actor;
use proptest::prelude::*;

fn header() -> Header {
    Header {
        program: "labyrinth test".into(),
        level: "flat-sine".into(),
        level_hash: "crc32:01234567".into(),
        loop_hz: 50.0,
        scenario: "2b".into(),
        sensing: "sim".into(),
        controller: "pid".into(),
        date: "2026-12-13T00:00:00Z".into(),
    }
}

fn record(tick: u64, run: u32, x: f64) -> Record {
    Record {
        tick,
        time_s: tick as f64 / 50.0,
        run,
        direction: if run.is_multiple_of(2) {
            Direction::Forward
        } else {
            Direction::Reverse
        },
        measured: (!tick.is_multiple_of(3)).then_some([x, 0.1 + x / 3.0]),
        position: [x, 0.1],
        velocity: [x * 1e-3, -0.02],
        tilt: [0.01, -0.003],
        stale: tick.is_multiple_of(7),
        negated: [tick.is_multiple_of(2), tick.is_multiple_of(5)],
        target: [x + 0.02, 0.1],
        nearest: [x, 0.1],
        desired_velocity: [0.06, 0.0],
        u: [0.05 * x, -1e-9],
        actor: [Actor::Pid, Actor::Lwpr4, Actor::Teacher, Actor::Human][tick as usize % 4],
        events: match tick % 5 {
            0 => vec![Event::RunStart],
            1 => vec![
                Event::Goal,
                Event::RunEnd {
                    outcome: Outcome::Finished,
                    rmsoe_mm: 1.25,
                    duration_s: 7.1,
                },
            ],
            2 => vec![Event::Fall],
            _ => vec![],
        },
    }
}

/// A recording's bytes: the header and `rows`.
fn bytes(rows: &[Record]) -> Vec<u8> {
    let mut text = header().encode();
    for r in rows {
        text.push_str(&r.encode());
    }
    text.into_bytes()
}

proptest! {
    #[test]
    fn a_row_reads_back_exactly(tick in 0u64..1_000_000, run in 0u32..500, x in -1.0f64..1.0,
                                tiny in -1e-300f64..1e-300) {
        let mut r = record(tick, run, x);
        r.u[1] = tiny;
        let text = r.encode();
        prop_assert_eq!(Record::decode(text.trim_end_matches('\n'), VERSION), Some(r));
    }
}

#[test]
fn the_writer_round_trips_a_session_exactly_and_never_overwrites() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("session.csv");
    let rows: Vec<Record> = (0..500)
        .map(|k| record(k, (k / 100) as u32, k as f64 * 1e-3))
        .collect();
    let writer = RecordingWriter::create(&path, &header(), false).unwrap();
    for r in &rows {
        writer.write(r);
    }
    assert_eq!(writer.finish().unwrap(), 500);
    let back = read_recording(&path).unwrap();
    assert_eq!(back.header, header());
    assert_eq!(back.records, rows);
    assert!(back.warnings.is_empty(), "{:?}", back.warnings);
    let again = RecordingWriter::create(&path, &header(), false);
    let err = again
        .err()
        .expect("an existing recording is not replaced")
        .to_string();
    assert!(
        err.contains("already exists") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(
        read_recording(&path).unwrap().records.len(),
        500,
        "untouched"
    );
    RecordingWriter::create(&path, &header(), true)
        .unwrap()
        .finish()
        .unwrap();
    assert!(read_recording(&path).unwrap().records.is_empty());
}

#[test]
fn a_file_cut_anywhere_in_its_last_row_loads_every_whole_row_before_it() {
    let rows: Vec<Record> = (0..20).map(|k| record(k, 0, k as f64 * 0.01)).collect();
    let full = bytes(&rows);
    let last_len = rows[19].encode().len();
    let last_start = full.len() - last_len;
    // Up to the row's last byte but its newline (a row whose newline alone is lost is whole).
    for cut in last_start..full.len() - 1 {
        let rec = parse_recording("cut.csv", &full[..cut]).unwrap();
        assert_eq!(rec.records, rows[..19], "cut at {cut}");
        if cut == last_start {
            assert!(rec.warnings.is_empty());
        } else {
            assert_eq!(rec.warnings.len(), 1, "cut at {cut}");
            assert!(
                rec.warnings[0].contains(&format!("byte {last_start}"))
                    && rec.warnings[0].contains("cut short"),
                "{:?}",
                rec.warnings
            );
        }
    }
    // The whole row without its newline is a whole record.
    let rec = parse_recording("cut.csv", &full[..full.len() - 1]).unwrap();
    assert_eq!(rec.records, rows);
}

#[test]
fn a_corrupted_row_is_reported_with_its_offset_and_the_rest_loads() {
    let rows: Vec<Record> = (0..10).map(|k| record(k, 0, k as f64 * 0.01)).collect();
    let mut data = bytes(&rows);
    let offset = data.len() - rows[4..].iter().map(|r| r.encode().len()).sum::<usize>();
    // Flip one digit inside row 4 (the tick field).
    data[offset] = if data[offset] == b'9' { b'8' } else { b'9' };
    let rec = parse_recording("bad.csv", &data).unwrap();
    let mut expected = rows.clone();
    expected.remove(4);
    assert_eq!(rec.records, expected);
    assert_eq!(rec.warnings.len(), 1);
    assert!(
        rec.warnings[0].contains(&format!("byte {offset}"))
            && rec.warnings[0].contains("corrupted"),
        "{:?}",
        rec.warnings
    );
}

#[test]
fn a_file_that_is_not_a_recording_is_refused_by_name() {
    let err = parse_recording("levels.ron", b"(name: \"x\")\n")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("levels.ron") && err.contains("not a labyrinth recording"),
        "{err}"
    );
    let mut other = header()
        .encode()
        .replace("labyrinth-recording 2", "labyrinth-recording 9");
    other.push_str(&record(1, 0, 0.0).encode());
    let err = parse_recording("new.csv", other.as_bytes())
        .unwrap_err()
        .to_string();
    assert!(err.contains("labyrinth-recording 9"), "{err}");
}

/// A row as format 1 wrote it (no `negated_*` columns), with its checksum.
fn version_1_row(r: &Record) -> String {
    let v2 = r.encode();
    let (body, _) = v2.trim_end().rsplit_once(',').unwrap();
    let mut fields: Vec<&str> = body.split(',').collect();
    fields.drain(13..15);
    let body = fields.join(",");
    format!("{body},{:08x}\n", crc32fast::hash(body.as_bytes()))
}

#[test]
fn a_format_1_recording_still_loads_and_says_its_commands_are_learned_as_sent() {
    let rows: Vec<Record> = (0..10).map(|k| record(k, 0, k as f64 * 0.01)).collect();
    let columns_v1 = "tick,time_s,run,direction,measured_x_m,measured_y_m,est_x_m,est_y_m,\
                      est_vx_mps,est_vy_mps,tilt_outer_rad,tilt_inner_rad,stale,target_x_m,\
                      target_y_m,nearest_x_m,nearest_y_m,desired_vx_mps,desired_vy_mps,\
                      u_outer_rad,u_inner_rad,actor,events,crc32\n";
    let mut text: String = header()
        .encode()
        .lines()
        .filter(|l| l.starts_with('#'))
        .map(|l| l.replace("labyrinth-recording 2", "labyrinth-recording 1") + "\n")
        .collect();
    text.push_str(columns_v1);
    for r in &rows {
        text.push_str(&version_1_row(r));
    }
    let rec = parse_recording("old.csv", text.as_bytes()).unwrap();
    assert_eq!(rec.version, 1);
    let expected: Vec<Record> = rows
        .iter()
        .map(|r| Record {
            negated: [false; 2],
            ..r.clone()
        })
        .collect();
    assert_eq!(rec.records, expected);
    assert_eq!(rec.warnings.len(), 1, "{:?}", rec.warnings);
    assert!(
        rec.warnings[0].contains("learned as sent"),
        "{:?}",
        rec.warnings
    );
    // A format-1 row is not a format-2 row: the checksum holds but the columns do not.
    assert_eq!(
        Record::decode(version_1_row(&rows[3]).trim_end(), VERSION),
        None
    );
}

#[test]
fn transitions_keep_each_command_as_sent_with_the_estimators_finding() {
    let rows: Vec<Record> = (0..12)
        .map(|k| {
            let mut r = record(k, 0, 0.01 * (k + 1) as f64);
            r.stale = false;
            r.negated = [k % 3 == 0, k % 4 == 0];
            r
        })
        .collect();
    let t = transitions(&rows, 2);
    assert_eq!(t.len(), 10);
    for (k, t) in t.iter().enumerate() {
        // The learner applies its mapping's sign (LWPR-4 negates where found so, LWPR-2 not).
        assert_eq!((t.u, t.negated), (rows[k].u, rows[k].negated), "tick {k}");
    }
}

#[test]
fn another_level_or_loop_rate_is_refused_for_pretraining() {
    let h = header();
    assert!(check_compatible(&h, "flat-sine", "crc32:01234567", 50.0).is_ok());
    let err = check_compatible(&h, "brio-easy", "crc32:89abcdef", 50.0).unwrap_err();
    assert!(
        err.contains("flat-sine") && err.contains("brio-easy"),
        "{err}"
    );
    let err = check_compatible(&h, "flat-sine", "crc32:01234567", 100.0).unwrap_err();
    assert!(err.contains("50 Hz") && err.contains("100 Hz"), "{err}");
    // Same name, edited level: refused too.
    assert!(check_compatible(&h, "flat-sine", "crc32:deadbeef", 50.0).is_err());
}

#[test]
fn transitions_stay_within_a_run_and_skip_stale_ticks() {
    let mut rows: Vec<Record> = (0..40)
        .map(|k| {
            let mut r = record(k, if k < 20 { 0 } else { 1 }, k as f64 * 0.01);
            r.stale = false;
            r
        })
        .collect();
    rows[30].stale = true;
    let t = transitions(&rows, 8);
    // Run 0: ticks 0..=11 start a transition; run 1: 20..=31, minus those whose window holds 30.
    let starts: Vec<f64> = t.iter().map(|t| (t.position[0] * 100.0).round()).collect();
    let expected: Vec<f64> = (0..=11).chain([20, 21, 31]).map(|k| k as f64).collect();
    assert_eq!(starts, expected);
    assert_eq!(t[0].next_velocity, rows[8].velocity);
}

#[test]
fn train_records_and_replay_summarises_and_eval_refuses_a_foreign_recording() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("easy.csv");
    let rec_s = rec.to_str().unwrap();
    common::labyrinth_ok([
        "train",
        "--level",
        "flat-maze-path",
        "--runs",
        "1",
        "--record",
        rec_s,
    ]);
    let summary = common::labyrinth_ok(["replay", rec_s, "--summary"]);
    assert!(summary.contains("pid on flat-maze-path"), "{summary}");
    assert!(
        summary.contains("\n1,Forward,") && summary.contains(",Finished,"),
        "{summary}"
    );
    assert!(
        summary.trim_end().ends_with("1 runs, 1 finished, 0 falls"),
        "{summary}"
    );
    // Recording again over it is refused, and the file is kept.
    let again = common::labyrinth_fails([
        "train",
        "--level",
        "flat-maze-path",
        "--runs",
        "1",
        "--record",
        rec_s,
    ]);
    assert!(again.contains("already exists"), "{again}");
    let out_dir = dir.path().join("out");
    let foreign = common::labyrinth_fails([
        "eval",
        "--scenario",
        "1",
        "--controller",
        "lwpr4",
        "--runs",
        "1",
        "--pretrain",
        rec_s,
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let err = foreign;
    assert!(
        err.contains("easy.csv") && err.contains("flat-maze-path") && err.contains("flat-sine"),
        "{err}"
    );
}

#[test]
fn a_recording_of_the_teacher_teaches_lwpr4_to_finish_2b() {
    // As a user would: record the reversal-aware teacher's 40 runs of 2b on one board, then
    // teach LWPR-4 from that file alone and let it play 30 runs of 2b on another board, with
    // nobody else teaching (each command identifies its own board's estimator first).
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("teacher.csv");
    let rec_s = rec.to_str().unwrap();
    let out = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    let teach_out = out("teach");
    common::labyrinth_ok([
        "eval",
        "--scenario",
        "2b",
        "--controller",
        "pid",
        "--runs",
        "40",
        "--seed",
        "1",
        "--record",
        rec_s,
        "--out",
        &teach_out,
    ]);
    // The file holds the teacher's 40 runs, fit to teach on this level.
    let recording = read_recording(&rec).unwrap();
    assert!(recording.records.len() > 40 * 300);
    let level = labyrinth::level::find_level("flat-sine-reversal").unwrap();
    let hash = labyrinth::record::level_hash(&level);
    let fits = check_compatible(&recording.header, "flat-sine-reversal", &hash, 50.0);
    assert!(fits.is_ok(), "{fits:?}");
    let horizon = labyrinth::control::learner::HORIZON_TICKS;
    let n = transitions(&recording.records, horizon).len();
    assert!(n > 40 * 250, "{n} transitions");
    let finished_of = |out_dir: &str| {
        let runs = std::fs::read_to_string(std::path::Path::new(out_dir).join("runs.csv")).unwrap();
        let mut lines = runs.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let column = header.iter().position(|&c| c == "finished").unwrap();
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), 30, "{runs}");
        rows.iter()
            .filter(|row| row.split(',').nth(column) == Some("true"))
            .count()
    };
    let play = |out_dir: &str, pretrain: Option<&str>| {
        let mut args = vec![
            "eval",
            "--scenario",
            "2b",
            "--controller",
            "lwpr4",
            "--runs",
            "30",
            "--seed",
            "2",
            "--teacher",
            "none",
            "--follow-sign-map",
            "--out",
            out_dir,
        ];
        args.extend(
            pretrain
                .map(|file| ["--pretrain", file])
                .into_iter()
                .flatten(),
        );
        common::labyrinth_ok(args);
        finished_of(out_dir)
    };
    // Every controller follows the estimator's sign map here. The same learner untaught, on the
    // same board, for comparison: since 2026-12-21 the PID beside LWPR-4 pushes each axis the way the estimator found the command acting where the
    // ball is, and the untaught learner finishes too (19 of 30 with the map's verdict lag, 23
    // before it; it had finished at most 3).
    let untaught = play(&out("untaught"), None);
    // Taught from the recording, it finishes a good share of its first 30 runs (20 of 30 on
    // 2026-12-21 with the map's verdict lag, 26 before it; 30 of 30 when a taught learner had
    // fine position fields).
    // Both lose most of their first runs: this board's estimator must find the reversal first.
    let taught = play(&out("taught"), Some(rec_s));
    eprintln!("2b from a recording: untaught {untaught}/30, taught {taught}/30 finished");
    assert!(taught >= 10, "taught: {taught}/30 finished");
}

#[test]
fn a_recorded_session_identifies_the_servo() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("session.csv");
    let model = dir.path().join("estimator.ron");
    let (rec_s, model_s) = (rec.to_str().unwrap(), model.to_str().unwrap());
    common::labyrinth_ok([
        "train",
        "--level",
        "flat-sine",
        "--runs",
        "12",
        "--board",
        "ideal",
        "--record",
        rec_s,
    ]);
    common::labyrinth_ok(["sysid", "--recording", rec_s, "--out", model_s]);
    let identified = labyrinth::estimation::EstimatorModel::load(&model).unwrap();
    let truth = labyrinth::sim::SimConfig::default().servo;
    let lag = truth.a / (truth.b * truth.k);
    // Closed-loop data from the PID identify less well than the excitation run does.
    for axis in [identified.outer, identified.inner] {
        assert!(
            (axis.k2 - truth.k2).abs() < 0.15 * truth.k2,
            "K₂ {}",
            axis.k2
        );
        // A PID's commands cannot tell a slower servo from a delay: their sum is what shows,
        // the ideal camera's tick of latency in it.
        let camera = 0.02;
        let tau = axis.a / axis.bk + axis.input_delay_s + identified.latency_ticks as f64 * 0.02;
        assert!(
            (tau - lag - camera).abs() < 0.25 * (lag + camera),
            "lag and delay {tau} s, true lag {lag} s and the camera's {camera} s"
        );
    }
}
