//! `cli render --env footstep3d` as GIF, one PNG frame and glTF, its refusals, and `cli eval
//! --render-failures` drawing every episode that did not succeed.

mod common;

use common::run_cli;

fn p(path: &std::path::Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn the_3d_view_is_written_in_every_format_and_failures_are_drawn() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set.json");
    run_cli(&["scenarios", "--n", "3", "--seed", "5", "--out", p(&set)]).unwrap();
    let render = |out: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "render",
            "--controller",
            "baseline",
            "--scenarios",
            p(&set),
            "--index",
            "1",
            "--max-steps",
            "2",
            "--out",
            p(out),
        ];
        // Small images, unless the case is about the size.
        if !extra.contains(&"--size") {
            args.extend(["--size", "320x240"]);
        }
        args.extend_from_slice(extra);
        run_cli(&args)
    };
    let gif = dir.path().join("ep.gif");
    let said = render(&gif, &["--env", "footstep3d", "--view", "side"]).unwrap();
    assert!(
        said.starts_with("scenario 1: timeout after 2 steps"),
        "{said}"
    );
    assert_eq!(&std::fs::read(&gif).unwrap()[..6], b"GIF89a");
    let frame = dir.path().join("frame.png");
    render(
        &frame,
        &["--env", "footstep3d", "--view", "top", "--frame", "3"],
    )
    .unwrap();
    assert_eq!(image_size(&frame), (320, 240));
    let glb = dir.path().join("ep.glb");
    render(&glb, &["--env", "footstep3d"]).unwrap();
    assert_eq!(&std::fs::read(&glb).unwrap()[..4], b"glTF");

    // Refusals name the option: 3D in 2D, an unknown format, a frame past the end, a size.
    let err = render(&gif, &[]).unwrap_err().to_string();
    assert!(err.contains("add --env footstep3d"), "{err}");
    let err = render(&dir.path().join("ep.mp4"), &["--env", "footstep3d"]).unwrap_err();
    assert!(err.to_string().contains(".png, .gif or .glb"), "{err}");
    let err = render(
        &frame,
        &["--env", "footstep3d", "--view", "top", "--frame", "9999"],
    );
    assert!(
        err.unwrap_err()
            .to_string()
            .contains("frame 9999: the film has")
    );
    let err = render(&gif, &["--env", "footstep3d", "--size", "10x10"]).unwrap_err();
    assert!(err.to_string().contains("from 64 to 4096"), "{err}");
    let err = render(&gif, &["--env", "footstep3d", "--frame-interval", "0"]).unwrap_err();
    assert!(err.to_string().contains("frame interval 0 s"), "{err}");

    // Two steps reach no goal: every episode is a timeout and gets its picture, 2D and 3D.
    for (env, extension) in [("footstep2d", "png"), ("footstep3d", "gif")] {
        let failures = dir.path().join(format!("failures-{env}"));
        let said = run_cli(&[
            "eval",
            "--controller",
            "baseline",
            "--scenarios",
            p(&set),
            "--env",
            env,
            "--max-steps",
            "2",
            "--size",
            "320x240",
            "--render-failures",
            p(&failures),
        ])
        .unwrap();
        for i in 0..3 {
            let file = failures.join(format!("scenario-{i}-timeout.{extension}"));
            assert!(file.is_file(), "{env}: no {}\n{said}", file.display());
        }
        assert_eq!(std::fs::read_dir(&failures).unwrap().count(), 3);
    }
    // The report draws them too, named after approach, set, environment and scenario.
    let failures = dir.path().join("failures-report");
    let said = run_cli(&[
        "report",
        "--scenarios",
        p(&set),
        "--baseline",
        "--envs",
        "footstep2d,footstep3d",
        "--noise",
        "off",
        "--max-steps",
        "2",
        "--paths",
        "--quiet",
        "--size",
        "320x240",
        "--out",
        p(&dir.path().join("report")),
        "--render-failures",
        p(&failures),
    ])
    .unwrap();
    assert!(said.contains("6 failed episodes drawn"), "{said}");
    let mut names: Vec<String> = std::fs::read_dir(&failures)
        .unwrap()
        .map(|f| f.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names[0],
        "baseline-tuned-set-footstep2d-scenario-0-timeout.png"
    );
    assert_eq!(
        names[5],
        "baseline-tuned-set-footstep3d-scenario-2-timeout.gif"
    );
}

/// Width and height of a PNG, from its header.
fn image_size(path: &std::path::Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let word = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    (word(16), word(20))
}
