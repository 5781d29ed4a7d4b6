//! Every kind of bad scene is refused with a non-zero exit and an error that names the key, and
//! never a panic. The corpus is `tests/bad_scenes/*.toml`; each file's first line says what the
//! error must contain (`# expect: TEXT`). Add a file to add a case.

use std::path::Path;
use std::process::Command;

fn check(path: &Path) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_liquidlight")).arg("check").arg(path).output().expect("run liquidlight");
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn every_bad_scene_is_refused_with_its_key_named() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_scenes");
    let mut cases = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        // Beside the scenes: files they read (a damaged WAV).
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let expect = text.lines().next().and_then(|l| l.strip_prefix("# expect: ")).expect("first line `# expect: …`");
        let (code, stderr) = check(&path);
        let name = path.file_name().unwrap().to_string_lossy();
        assert_eq!(code, Some(1), "{name}: exit code; stderr:\n{stderr}");
        assert!(!stderr.contains("panicked"), "{name} panicked:\n{stderr}");
        assert!(stderr.contains(expect), "{name}: error should contain {expect:?}, got:\n{stderr}");
        assert!(stderr.contains(&*path.to_string_lossy()), "{name}: error should name the file:\n{stderr}");
        cases += 1;
    }
    assert!(cases >= 30, "the corpus lost files: {cases}");
}

#[test]
fn errors_carry_line_and_column() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_scenes/block_outside_box.toml");
    let (_, stderr) = check(&path);
    // `max = [1.5, 0.5]` is on line 18 of the file, its value starting in column 7.
    assert!(stderr.contains(&format!("{}:18:7: [[block]] #1 `max`", path.display())), "{stderr}");
    assert!(stderr.contains("^^^^^^^^^^"), "a caret under the value: {stderr}");
}

#[test]
fn several_problems_are_all_reported() {
    let dir = tempdir("several");
    let path = dir.join("two.toml");
    std::fs::write(
        &path,
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/dam_break_2d.toml"))
            .unwrap()
            .replace("h = 0.068", "h = -1")
            .replace("count = 3000", "count = 0"),
    )
    .unwrap();
    let (code, stderr) = check(&path);
    assert_eq!(code, Some(1));
    assert!(stderr.contains("2 problems"), "{stderr}");
    assert!(stderr.contains("`h`") && stderr.contains("`count`"), "{stderr}");
}

#[test]
fn unreadable_scene_file() {
    let (code, stderr) = check(Path::new("/nonexistent/scene.toml"));
    assert_eq!(code, Some(1));
    assert!(stderr.contains("cannot read scene file /nonexistent/scene.toml"), "{stderr}");
    let (code, stderr) = check(Path::new(env!("CARGO_MANIFEST_DIR")));
    assert_eq!(code, Some(1), "a folder is not a scene: {stderr}");
}

fn tempdir(name: &str) -> std::path::PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bad_scenes").join(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
