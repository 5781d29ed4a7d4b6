//! Files that appear complete or not at all: written to a hidden temporary name beside the
//! target and renamed over it on `commit`. Dropped uncommitted (an error, a panic, Ctrl-C
//! unwinding), the temporary file is removed.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::OutputError;

#[derive(Debug)]
pub struct AtomicFile {
    target: PathBuf,
    temp: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    pub fn create(target: &Path) -> Result<Self, OutputError> {
        let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let temp = target.with_file_name(format!(".{name}.partial"));
        let file = File::create(&temp).map_err(|e| OutputError::new("cannot create", &temp, e))?;
        Ok(Self { target: target.to_owned(), temp, writer: Some(BufWriter::with_capacity(1 << 16, file)) })
    }

    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("writer taken only by commit")
    }

    /// Flushes and renames the file into place. No fsync: the rename alone means a crashed or
    /// interrupted run never shows a truncated file, and syncing every frame would cost more
    /// than encoding it.
    pub fn commit(mut self) -> Result<(), OutputError> {
        let writer = self.writer.take().expect("commit once");
        let file = writer.into_inner().map_err(|e| OutputError::new("cannot write", &self.temp, e.into_error()))?;
        drop(file);
        std::fs::rename(&self.temp, &self.target)
            .map_err(|e| OutputError::new("cannot rename into place", &self.target, e))
    }

    pub fn target(&self) -> &Path {
        &self.target
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer().write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.writer().flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.take().is_some() {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}
