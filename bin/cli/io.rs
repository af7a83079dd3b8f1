//! Output files: checked before the work, written atomically after it.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Fails early, with the path in the message, when `path` cannot be created.
pub fn check_writable(path: &Path) -> Result<()> {
    let dir = parent(path);
    if !dir.is_dir() {
        anyhow::bail!(
            "{}: cannot write: the directory {} does not exist",
            path.display(),
            dir.display()
        );
    }
    if path.is_dir() {
        anyhow::bail!("{}: cannot write: it is a directory", path.display());
    }
    let tmp = temp_path(path);
    fs::File::create(&tmp).with_context(|| format!("{}: cannot write", path.display()))?;
    let _ = fs::remove_file(&tmp);
    Ok(())
}

/// True when `path` exists and is not a regular file: a device such as `/dev/null` or a named
/// pipe. Such a target is written directly, because renaming a temporary over it would replace
/// the device with a file.
fn is_special(path: &Path) -> bool {
    fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir())
}

/// Writes `bytes` to a temporary file beside `path`, then renames it into place, so that a
/// reader never sees a half-written file and a failure leaves nothing behind. A device or pipe
/// (see [`is_special`]) is written directly.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if is_special(path) {
        return fs::OpenOptions::new()
            .write(true)
            .open(path)
            .and_then(|mut f| f.write_all(bytes))
            .with_context(|| format!("{}: cannot write", path.display()));
    }
    let tmp = temp_path(path);
    let result = (|| -> std::io::Result<()> {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("{}: cannot write", path.display()));
    }
    Ok(())
}

/// A file written through a temporary beside it and renamed into place by
/// [`AtomicFile::commit`]; dropped without a commit, it removes the temporary, so an
/// interrupted or failed run leaves nothing behind. For outputs written piece by piece.
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    file: Option<std::io::BufWriter<fs::File>>,
}

impl AtomicFile {
    /// Creates the temporary file for `path` (a device or pipe is opened directly instead).
    pub fn create(path: &Path) -> Result<AtomicFile> {
        let special = is_special(path);
        let tmp = if special {
            path.to_path_buf()
        } else {
            temp_path(path)
        };
        let f = if special {
            fs::OpenOptions::new().write(true).open(path)
        } else {
            fs::File::create(&tmp)
        }
        .with_context(|| format!("{}: cannot write", path.display()))?;
        Ok(AtomicFile {
            path: path.to_path_buf(),
            tmp,
            file: Some(std::io::BufWriter::with_capacity(1 << 16, f)),
        })
    }

    /// The file being written until the commit.
    pub fn tmp(&self) -> &Path {
        &self.tmp
    }

    /// Flushes, syncs and renames the temporary into place.
    pub fn commit(mut self) -> Result<()> {
        let f = self.file.take().expect("committed once");
        let direct = self.tmp == self.path;
        let result = (|| -> std::io::Result<()> {
            let f = f.into_inner().map_err(|e| e.into_error())?;
            if direct {
                return Ok(());
            }
            f.sync_all()?;
            fs::rename(&self.tmp, &self.path)
        })();
        result.with_context(|| format!("{}: cannot write", self.path.display()))
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.as_mut().expect("not committed").write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.file.as_mut().expect("not committed").flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        // After a successful commit the temporary has been renamed and this does nothing.
        self.file.take();
        if self.tmp != self.path {
            let _ = fs::remove_file(&self.tmp);
        }
    }
}
