//! Integration tests of the recorder: a short episode logged to memory and to a file.

#![allow(clippy::unwrap_used)]

use std::collections::{BTreeMap, BTreeSet};

use copre_robot::math::{Isometry3, Vector3};
use copre_robot::models::arx_l5;
use copre_viz::{BeliefCell, CandidateMark, EpisodeRecorder, ObjectShape, paths};
use re_sdk::log::{Chunk, LogMsg};

/// Logs a short episode: the ARX moving, a cup, a few belief cells, two candidates, a contact
/// and the detector's score.
fn episode(rec: &mut EpisodeRecorder) {
    let chain = arx_l5().unwrap();
    assert!(rec.log_arm_geometry(&chain).unwrap() >= 10);
    let cup = ObjectShape::Cylinder {
        radius_m: 0.04,
        half_height_m: 0.05,
    };
    for k in 0..20 {
        let t = 0.032 * k as f64;
        rec.set_time(t, k);
        let q: Vec<f64> = (0..chain.dof())
            .map(|j| 0.02 * k as f64 * (j as f64 + 1.0))
            .collect();
        rec.log_arm_pose(&chain, &q).unwrap();
        rec.log_object(
            "cup",
            &cup,
            &Isometry3::translation(0.3, 0.0, 0.05),
            [240, 240, 230],
        )
        .unwrap();
        rec.log_detector(Some(0.1 * k as f64)).unwrap();
    }
    rec.log_contact(
        &Vector3::new(0.26, 0.0, 0.07),
        Some(&Vector3::new(-2.0, 0.0, 0.0)),
        "contact at 0.61 s",
    )
    .unwrap();
    rec.log_belief(
        0.01,
        &[
            BeliefCell {
                center_m: Vector3::new(0.265, 0.0, 0.07),
                probability: 0.9,
            },
            BeliefCell {
                center_m: Vector3::new(0.275, 0.0, 0.07),
                probability: 0.6,
            },
        ],
    )
    .unwrap();
    rec.log_candidates(&[
        CandidateMark {
            id: 3,
            world_from_target: Isometry3::translation(0.3, 0.08, 0.025),
            score: -1.2,
            rank: 0,
        },
        CandidateMark {
            id: 0,
            world_from_target: Isometry3::translation(0.3, 0.0, 0.025),
            score: -7.5,
            rank: 1,
        },
    ])
    .unwrap();
    rec.log_ee_path().unwrap();
    rec.log_info("placed").unwrap();
    rec.finish().unwrap();
}

#[test]
fn a_short_episode_has_every_entity_and_both_timelines() {
    let (mut rec, storage) = EpisodeRecorder::in_memory("copre_viz_test").unwrap();
    episode(&mut rec);
    let msgs = storage.take();
    let mut entities: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut blueprint_chunks = 0;
    for msg in &msgs {
        if let LogMsg::ArrowMsg(store, arrow) = msg {
            let chunk = Chunk::from_arrow_msg(arrow).unwrap();
            if store.kind() == re_sdk::StoreKind::Blueprint {
                blueprint_chunks += 1;
                continue;
            }
            let timelines = entities.entry(chunk.entity_path().to_string()).or_default();
            for name in chunk.timelines().keys() {
                timelines.insert(name.to_string());
            }
        }
    }
    assert!(blueprint_chunks > 0, "no blueprint was sent");
    let has = |p: &str| entities.keys().any(|e| e == &format!("/{p}") || e == p);
    for p in [
        paths::WORLD,
        "world/arm/base_link/collision_0",
        "world/arm/link1",
        "world/arm/link6",
        "world/objects/cup",
        "world/objects/cup/shape",
        paths::BELIEF,
        paths::CANDIDATES,
        paths::EE_PATH,
        paths::CONTACTS,
        paths::CONTACT_FORCES,
        paths::DETECTOR_SCORE,
        paths::DETECTOR_THRESHOLD,
        paths::EVENTS,
    ] {
        assert!(has(p), "missing {p} in {:?}", entities.keys());
    }
    // Moving things are on both timelines (and the SDK's own `log_time`); static geometry on
    // none.
    let timelines = |p: &str| {
        entities
            .iter()
            .find(|(e, _)| e.trim_start_matches('/') == p)
            .map(|(_, t)| t.clone())
            .unwrap()
    };
    let both: BTreeSet<String> = [paths::TIME_SECS, paths::SAMPLE]
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert!(timelines("world/arm/link3").is_superset(&both));
    assert!(timelines(paths::DETECTOR_SCORE).is_superset(&both));
    assert!(timelines("world/arm/link3/collision_0").is_empty());
}

#[test]
fn an_unfinished_rrd_leaves_the_old_file_and_no_partial() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("episode.rrd");
    std::fs::write(&file, "old").unwrap();
    {
        let rec = EpisodeRecorder::to_file("copre_viz_test", &file).unwrap();
        rec.log_info("started").unwrap();
        // Dropped without finish (an error, an interrupt).
    }
    assert_eq!(std::fs::read(&file).unwrap(), b"old");
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn a_written_rrd_opens_with_the_rerun_cli_when_available() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("episode.rrd");
    {
        let mut rec = EpisodeRecorder::to_file("copre_viz_test", &file).unwrap();
        episode(&mut rec);
    }
    let bytes = std::fs::read(&file).unwrap();
    assert!(bytes.len() > 1000, "{} bytes", bytes.len());
    assert_eq!(&bytes[..4], b"RRF2", "not an rrd file");
    // CI installs the Python SDK (and its `rerun` CLI) in target/ci-venv.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let cli = std::env::var_os("COPRE_RERUN_CLI")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| root.join("target/ci-venv/bin/rerun"));
    if !cli.exists() {
        eprintln!("skipping the CLI check: {} not found", cli.display());
        return;
    }
    let out = std::process::Command::new(&cli)
        .args(["rrd", "print"])
        .arg(&file)
        .env("RERUN_ANALYTICS", "0")
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "rerun rrd print failed:\n{text}");
    for want in [
        "world/arm/link1",
        "detector/normalized_score",
        "world/contacts",
    ] {
        assert!(text.contains(want), "missing {want} in\n{text}");
    }
}
