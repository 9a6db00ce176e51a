//! Files that grow by whole records, and files written whole: the two ways
//! every output of a run reaches the disk. Each record is appended with one
//! write, so that a killed run leaves the file complete up to its last row; a
//! write that fails (a full disk) is cut back to the last whole row. A whole
//! file is written beside its name and renamed into place. Used by every
//! output module; it uses none of them.

use crate::rows;
use serde::Serialize;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

/// A file that grows by whole records.
pub struct Appender {
    path: PathBuf,
    file: File,
    len: u64,
}

impl Appender {
    /// A new file of rows `T`, holding their header.
    pub fn create<T: Serialize + Default>(path: PathBuf) -> std::io::Result<Self> {
        Self::with_header(path, &rows::header::<T>())
    }

    /// A new file holding `header`.
    pub fn with_header(path: PathBuf, header: &str) -> std::io::Result<Self> {
        let file = File::create(&path)?;
        let mut a = Appender { path, file, len: 0 };
        a.append(header)?;
        Ok(a)
    }

    /// The file as it was at a checkpoint: cut back to `len` bytes. A file
    /// shorter than that has lost rows the run had written.
    pub fn reopen(path: PathBuf, len: u64) -> Result<Self, String> {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(&path)
            .map_err(|e| format!("{}: cannot be reopened: {e}", path.display()))?;
        let now = file
            .metadata()
            .map_err(|e| format!("{}: {e}", path.display()))?
            .len();
        if now < len {
            return Err(format!(
                "{}: has {now} bytes where the checkpoint counted {len}: the file was cut or replaced \
                 since the run wrote it",
                path.display()
            ));
        }
        file.set_len(len)
            .map_err(|e| format!("{}: cannot be cut back: {e}", path.display()))?;
        let mut a = Appender { path, file, len };
        use std::io::Seek;
        a.file
            .seek(std::io::SeekFrom::Start(len))
            .map_err(|e| format!("{}: {e}", a.path.display()))?;
        Ok(a)
    }

    /// Appends `rows` in one write.
    pub fn append_rows<T: Serialize>(&mut self, rows: &[T]) -> std::io::Result<()> {
        self.append(&rows::lines(rows))
    }

    /// Appends whole rows; on failure cuts the file back to what it held.
    pub fn append(&mut self, rows: &str) -> std::io::Result<()> {
        if rows.is_empty() {
            return Ok(());
        }
        match self.file.write_all(rows.as_bytes()) {
            Ok(()) => {
                self.len += rows.len() as u64;
                Ok(())
            }
            Err(e) => {
                let _ = self.file.set_len(self.len);
                use std::io::Seek;
                let _ = self.file.seek(std::io::SeekFrom::Start(self.len));
                Err(e)
            }
        }
    }

    pub fn len(&self) -> u64 {
        self.len
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Writes a whole file (the summary) beside its name and renames it into
/// place: a kill leaves the old file or the new one, never half of one.
pub fn write_whole(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let beside = writing(path);
    std::fs::write(&beside, bytes)?;
    std::fs::rename(&beside, path)
}

/// The name a file is written under before it is renamed into place.
pub fn writing(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".writing");
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reopened_file_continues_from_its_checkpoint_length() {
        let dir = std::env::temp_dir().join(format!("dem-append-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.csv");
        let mut a = Appender::with_header(path.clone(), "h\n").unwrap();
        a.append("1\n").unwrap();
        let at = a.len();
        a.append("2\n3\n").unwrap();
        drop(a);
        let mut b = Appender::reopen(path.clone(), at).unwrap();
        b.append("2\n").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "h\n1\n2\n");
        let e = Appender::reopen(path, 100).err().unwrap();
        assert!(
            e.contains("has 6 bytes where the checkpoint counted 100"),
            "{e}"
        );
    }

    #[test]
    fn a_failed_write_leaves_the_rows_before_it() {
        // /dev/full takes no byte: the write fails as on a full disk.
        let Ok(mut a) = Appender::with_header("/dev/full".into(), "") else {
            return; // not Linux
        };
        assert!(a.append("1\n").is_err());
        assert_eq!(a.len(), 0);
    }
}
