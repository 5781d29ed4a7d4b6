//! Fuzzing the scene parser: arbitrary text and random edits of real scenes (the shipped ones
//! and the bad-scene corpus) must give a scene or a located error, never a panic; and a scene
//! that validates can be summarised (counts, frames, memory) without panicking either.
//! Found failures are kept by proptest under `proptest-regressions/` and replayed first.

use proptest::prelude::*;

use liquidlight::scene::{BUILTIN, Scene};

fn corpus() -> Vec<String> {
    let mut texts: Vec<String> = BUILTIN.iter().map(|b| b.text.to_owned()).collect();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_scenes");
    for e in std::fs::read_dir(dir).unwrap() {
        texts.push(std::fs::read_to_string(e.unwrap().path()).unwrap());
    }
    texts
}

/// What a user might type in place of a value, and some that nobody should.
const TOKENS: &[&str] = &[
    "0",
    "-1",
    "1e39",
    "-1e39",
    "nan",
    "inf",
    "-inf",
    "1e-45",
    "18446744073709551616",
    "9223372036854775807",
    "\"\"",
    "\"x\"",
    "[]",
    "[1]",
    "[1, 2, 3, 4]",
    "[[1]]",
    "{}",
    "{a = 1}",
    "true",
    "1979-05-27",
    "'\\u0000'",
    "[[block]]",
    "[render]",
    "[[fluid]]",
    "=",
    "\n",
    "#",
    "\"#zzzzzz\"",
    "0.000001",
    "1e9",
    "\"random\"",
];

/// Applies `edits` (position fraction, kind, token) to `text`.
fn mutate(text: &str, edits: &[(f64, u8, usize)]) -> String {
    let mut s = text.to_owned();
    for &(at, kind, token) in edits {
        let mut i = ((s.len() as f64) * at) as usize;
        while i > 0 && !s.is_char_boundary(i) {
            i -= 1;
        }
        let tok = TOKENS[token % TOKENS.len()];
        match kind % 3 {
            0 => s.insert_str(i, tok),
            1 => {
                let mut j = (i + 1 + token % 12).min(s.len());
                while j < s.len() && !s.is_char_boundary(j) {
                    j += 1;
                }
                s.replace_range(i..j, tok);
            }
            _ => {
                let mut j = (i + token % 40).min(s.len());
                while j < s.len() && !s.is_char_boundary(j) {
                    j += 1;
                }
                s.replace_range(i..j, "");
            }
        }
    }
    s
}

fn parse_and_summarise(text: &str) {
    if let Ok(scene) = Scene::parse(text, "fuzz") {
        let _ = (scene.particle_count(), scene.steps(), scene.frame_count());
        for k in 0..scene.frame_count().min(3) {
            let _ = scene.frame_step(k);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,400}") {
        parse_and_summarise(&text);
    }

    #[test]
    fn edited_scenes_never_panic(which in 0usize..64, edits in prop::collection::vec((0.0..1.0f64, any::<u8>(), any::<usize>()), 1..6)) {
        let corpus = corpus();
        let text = mutate(&corpus[which % corpus.len()], &edits);
        parse_and_summarise(&text);
    }
}
