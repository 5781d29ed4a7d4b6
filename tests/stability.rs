//! Runs that go unstable stop cleanly: the documented exit code (3), a message with the step,
//! time, particle, quantity and a suggested dt, and every frame written so far intact, the GIF
//! finished and playable. Adaptive stepping keeps the same scene stable.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The thesis dam break with its dt made ten times too large (and fps lowered to one frame per
/// step at most); `extra` goes into [time].
fn too_large_dt(name: &str, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/dam_break_2d.toml"))
        .unwrap()
        .replace("dt = 0.004", &format!("dt = 0.04\n{extra}"))
        .replace("fps = 30", "fps = 25");
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("stability").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("scene.toml"), text).unwrap();
    dir
}

fn render(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_liquidlight"))
        .current_dir(dir)
        .args(["render", "scene.toml", "--quiet", "--gif", "out.gif", "--out", "frames"])
        .args(args)
        .output()
        .expect("run liquidlight")
}

fn gif_frames(path: &Path) -> usize {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options.read_info(std::fs::File::open(path).expect("GIF written")).expect("GIF header");
    let mut frames = 0;
    while decoder.read_next_frame().expect("GIF decodes to the end").is_some() {
        frames += 1;
    }
    frames
}

#[test]
fn a_dt_ten_times_too_large_stops_with_code_3_keeping_a_playable_gif() {
    let dir = too_large_dt("blowup", "");
    let o = render(&dir, &[]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{stderr}");
    for part in ["became unstable at step", "(t = ", "particle ", "the CFL condition suggests [time] dt ≤"] {
        assert!(stderr.contains(part), "message lacks {part:?}: {stderr}");
    }
    let pngs: Vec<_> = std::fs::read_dir(dir.join("frames")).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert!(!pngs.is_empty(), "frames before the blow-up are kept");
    assert!(pngs.iter().all(|n| n.to_string_lossy().starts_with("frame_")), "no partial files: {pngs:?}");
    assert_eq!(gif_frames(&dir.join("out.gif")), pngs.len(), "the GIF holds every frame written");
    assert!(!dir.join(".out.gif.partial").exists());
}

#[test]
fn adaptive_stepping_keeps_the_same_scene_stable() {
    let dir = too_large_dt("adaptive", "adaptive = true");
    let o = render(&dir, &["--duration", "1.5"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Frames still come every 1/fps: t = 0 … 1.5 s at 25 fps.
    assert_eq!(gif_frames(&dir.join("out.gif")), 38);
}
