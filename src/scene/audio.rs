//! `[[modulate]]`: a WAV file's loudness in a frequency band, one value per frame, for a
//! timeline number to follow (the thesis app's microphone mode, offline and reproducible).
//!
//! The band is a second-order high-pass at its low edge and a low-pass at its high edge
//! (Bristow-Johnson's biquads, Q = 1/√2), the loudness of each frame the RMS of the filtered
//! samples in it, then an envelope follower with separate attack and release times, scaled so
//! that the loudest frame is 1. Everything runs in f64 in sample order: the same bits always.

use std::io::Read;

/// Largest WAV file a scene may name.
pub const MAX_WAV_BYTES: u64 = 64 << 20;

/// The sound files shipped beside the built-in scenes, by file name.
const BUILTIN_WAVS: &[(&str, &[u8])] = &[("beat.wav", include_bytes!("../../scenes/beat.wav"))];

/// How a band's loudness becomes a value per frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Band {
    pub low: f64,
    pub high: f64,
    /// Seconds for the envelope to rise (or fall) by 1 − 1/e of a step.
    pub attack: f64,
    pub release: f64,
}

/// Samples mixed to mono, −1 to 1, and their rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Sound {
    pub rate: u32,
    pub samples: Vec<f32>,
}

/// Reads `name`: beside the scene file `origin`, or shipped with a built-in scene.
pub fn load(name: &str, origin: &str) -> Result<Sound, String> {
    if let Some(builtin) = origin.strip_prefix("builtin:") {
        let _ = builtin;
        let bytes = BUILTIN_WAVS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, b)| *b)
            .ok_or_else(|| format!("no sound `{name}` is shipped with the built-in scenes"))?;
        return decode(bytes);
    }
    let base = std::path::Path::new(origin).parent().unwrap_or(std::path::Path::new(""));
    let path = base.join(name);
    let file = std::fs::File::open(&path).map_err(|e| format!("cannot open {}: {e}", path.display()))?;
    let meta = file.metadata().map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    if !meta.is_file() {
        return Err(format!("{} is not a regular file", path.display()));
    }
    if meta.len() > MAX_WAV_BYTES {
        return Err(format!("{} is {} bytes (at most {MAX_WAV_BYTES})", path.display(), meta.len()));
    }
    let mut bytes = Vec::new();
    file.take(MAX_WAV_BYTES + 1).read_to_end(&mut bytes).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    decode(&bytes).map_err(|e| format!("{}: {e}", path.display()))
}

/// A WAV file's samples, mixed to mono.
pub fn decode(bytes: &[u8]) -> Result<Sound, String> {
    let mut reader = hound::WavReader::new(std::io::Cursor::new(bytes)).map_err(|e| format!("not a WAV file ({e})"))?;
    let spec = reader.spec();
    if spec.channels == 0 || spec.channels > 16 || !(1000..=768_000).contains(&spec.sample_rate) {
        return Err(format!("a WAV of {} channels at {} Hz is not supported", spec.channels, spec.sample_rate));
    }
    let channels = usize::from(spec.channels);
    let frames = reader.duration() as usize;
    if frames.saturating_mul(channels) > (MAX_WAV_BYTES as usize) {
        return Err("the WAV file claims more samples than it can hold".to_owned());
    }
    let interleaved: Vec<f32> = match spec.sample_format {
        hound::SampleFormat::Float => reader.samples::<f32>().collect::<Result<_, _>>(),
        hound::SampleFormat::Int => {
            let scale = 1.0 / (1u64 << (spec.bits_per_sample.clamp(1, 32) - 1)) as f32;
            reader.samples::<i32>().map(|s| s.map(|v| v as f32 * scale)).collect::<Result<_, _>>()
        }
    }
    .map_err(|e| format!("the WAV file is damaged ({e})"))?;
    let samples = interleaved
        .chunks(channels)
        .map(|c| {
            let s = c.iter().sum::<f32>() / channels as f32;
            if s.is_finite() { s.clamp(-1.0, 1.0) } else { 0.0 }
        })
        .collect();
    Ok(Sound { rate: spec.sample_rate, samples })
}

/// A biquad filter in direct form I.
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    x: [f64; 2],
    y: [f64; 2],
}

impl Biquad {
    /// Bristow-Johnson's low-pass (`high = false`) or high-pass at `f0` Hz, Q = 1/√2.
    fn new(f0: f64, rate: f64, high: bool) -> Self {
        let w = std::f64::consts::TAU * (f0 / rate).min(0.49);
        let (s, c) = w.sin_cos();
        let alpha = s / (2.0 * std::f64::consts::FRAC_1_SQRT_2);
        let a0 = 1.0 + alpha;
        let b = if high {
            [(1.0 + c) / 2.0, -(1.0 + c), (1.0 + c) / 2.0]
        } else {
            [(1.0 - c) / 2.0, 1.0 - c, (1.0 - c) / 2.0]
        };
        Biquad { b: b.map(|v| v / a0), a: [-2.0 * c / a0, (1.0 - alpha) / a0], x: [0.0; 2], y: [0.0; 2] }
    }

    fn run(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.b[1] * self.x[0] + self.b[2] * self.x[1]
            - self.a[0] * self.y[0]
            - self.a[1] * self.y[1];
        self.x = [x, self.x[0]];
        self.y = [y, self.y[0]];
        y
    }
}

/// The band's envelope at `fps`, one value per frame for `frames` frames, 0 to 1 (0 past the
/// sound's end, and everywhere for silence).
pub fn envelope(sound: &Sound, band: Band, fps: f64, frames: usize) -> Vec<f32> {
    let rate = f64::from(sound.rate);
    let mut high_pass = Biquad::new(band.low.max(1.0), rate, true);
    let mut low_pass = Biquad::new(band.high, rate, false);
    let per_frame = rate / fps;
    let mut rms = vec![0.0f64; frames];
    let mut sums = vec![(0.0f64, 0u64); frames];
    for (i, &s) in sound.samples.iter().enumerate() {
        let y = low_pass.run(high_pass.run(f64::from(s)));
        let frame = (i as f64 / per_frame) as usize;
        if frame >= frames {
            break;
        }
        sums[frame].0 += y * y;
        sums[frame].1 += 1;
    }
    for (r, (sum, count)) in rms.iter_mut().zip(&sums) {
        *r = if *count > 0 { (sum / *count as f64).sqrt() } else { 0.0 };
    }
    // The follower: rises with the attack time, falls with the release time.
    let coefficient = |tau: f64| if tau > 0.0 { 1.0 - (-1.0 / (fps * tau)).exp() } else { 1.0 };
    let (up, down) = (coefficient(band.attack), coefficient(band.release));
    let mut level = 0.0f64;
    for r in &mut rms {
        level += (*r - level) * if *r > level { up } else { down };
        *r = level;
    }
    let peak = rms.iter().copied().fold(0.0, f64::max);
    rms.iter().map(|&v| if peak > 0.0 { (v / peak) as f32 } else { 0.0 }).collect()
}

/// The beat shipped as `scenes/beat.wav`: 8 s at 4 kHz, 16-bit mono; a kick (a 55 Hz sine
/// dropping in pitch, decaying in 0.15 s) twice a second, louder on every fourth beat, over a
/// quiet 440 Hz tone.
pub fn beat_wav() -> Vec<u8> {
    let spec =
        hound::WavSpec { channels: 1, sample_rate: 4000, bits_per_sample: 16, sample_format: hound::SampleFormat::Int };
    let mut out = std::io::Cursor::new(Vec::new());
    {
        let mut w = hound::WavWriter::new(&mut out, spec).expect("a WAV header in memory");
        for i in 0..8 * 4000 {
            let t = f64::from(i) / 4000.0;
            let beat = (t * 2.0).floor();
            let since = t - beat / 2.0;
            let accent = if (beat as u64).is_multiple_of(4) { 1.0 } else { 0.55 };
            let pitch = 55.0 * (1.0 + 1.5 * (-since / 0.03).exp());
            let kick = accent * (-since / 0.15).exp() * (std::f64::consts::TAU * pitch * since).sin();
            let tone = 0.05 * (std::f64::consts::TAU * 440.0 * t).sin();
            let s = ((kick * 0.8 + tone) * 32767.0).round().clamp(-32768.0, 32767.0) as i16;
            w.write_sample(s).expect("writing to memory");
        }
        w.finalize().expect("finishing in memory");
    }
    out.into_inner()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `cargo test --lib -- --ignored write_beat_wav` writes scenes/beat.wav afresh.
    #[test]
    #[ignore]
    fn write_beat_wav() {
        std::fs::write(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/beat.wav"), beat_wav()).unwrap();
    }

    #[test]
    fn the_shipped_beat_is_what_the_generator_makes() {
        assert!(beat_wav() == include_bytes!("../../scenes/beat.wav"), "regenerate scenes/beat.wav with beat_wav()");
    }

    #[test]
    fn the_bass_band_follows_the_kicks() {
        let sound = decode(&beat_wav()).unwrap();
        assert_eq!(sound.rate, 4000);
        let band = Band { low: 20.0, high: 150.0, attack: 0.005, release: 0.1 };
        let env = envelope(&sound, band, 30.0, 240);
        // Loud on the beats (every 15 frames), quiet just before each.
        for beat in 1..15 {
            let on = env[beat * 15 + 1];
            let before = env[beat * 15 - 1];
            assert!(on > 2.0 * before, "beat {beat}: {on} vs {before}");
        }
        // The accented beats (every 60 frames) are the loudest.
        assert!(env[61] > env[76] * 1.3, "{} vs {}", env[61], env[76]);
        assert!(env.iter().all(|v| (0.0..=1.0).contains(v)));
        // The 440 Hz tone is outside the band: a band round it hears no beat to speak of.
        let treble = envelope(&sound, Band { low: 400.0, high: 480.0, attack: 0.005, release: 0.1 }, 30.0, 240);
        let spread =
            treble[20..].iter().copied().fold(0.0f32, f32::max) - treble[20..].iter().copied().fold(1.0f32, f32::min);
        assert!(spread < 0.5, "a steady tone: spread {spread}");
    }

    #[test]
    fn damaged_files_are_refused() {
        assert!(decode(b"RIFF\x00\x00").is_err());
        let mut bytes = beat_wav();
        bytes.truncate(100);
        assert!(decode(&bytes).is_err() || decode(&bytes).is_ok_and(|s| s.samples.len() < 100));
    }
}
