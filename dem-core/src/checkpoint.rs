//! Checkpoint files: a saved run ([`Saved`]) with the scene it belongs to and
//! the state of the tool that drives it, in one versioned, checksummed file.
//!
//! A file is written beside its final name, flushed to the disk, and renamed
//! over it, the one before kept as `checkpoint.prev.dem`: a run killed at any
//! moment, even mid-write, leaves at least one complete checkpoint. A file is
//! checked whole (magic, format version, length, CRC-32) before anything in
//! it is decoded, so a truncated, damaged or foreign file is refused, never
//! half-loaded.
//!
//! Layout: `MAGIC` (8 bytes), format version (u32), payload length (u64),
//! CRC-32 of the payload (u32), all little-endian, then the payload: the
//! [`Checkpoint`] in postcard's encoding (integers as varints, floats as their
//! exact bytes).

use crate::backend::Saved;
use crate::error::SceneError;
use crate::model::Model;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The first bytes of every checkpoint file.
pub const MAGIC: &[u8; 8] = b"DEMCKPT\n";
/// The layout of the payload; a file of another version is refused.
/// 2: the command's VTK progress, the CPU record's poured count, the GPU's
/// contact counts beside each force (issue 14). 3: the wall loads (the
/// backends' last wall contacts, the command's wall-load files and setting).
/// 4: the GPU's positions in voxels and its walls' origins (issue 15).
/// 5: the CPU record's positions as their two exact parts (a voxel's centre
/// and offset in f32, whose f64 sum can lose an offset's low bits).
/// 6: the command's wall-load window, class file and field frames, its
/// fields and wall-load settings (issue 26).
pub const FORMAT_VERSION: u32 = 6;
const HEADER: usize = 8 + 4 + 8 + 4;

/// The newest checkpoint of a run folder, and the one before it.
pub const NEWEST: &str = "checkpoint.dem";
pub const PREVIOUS: &str = "checkpoint.prev.dem";

/// One checkpoint: the saved run, the scene it came from, and `driver`, what
/// the driving tool needs to carry on (`dem-validate run` keeps the lengths of
/// its output files and its own counters there).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint<D> {
    /// The scene's own text, and the file it was read from.
    pub scene_text: String,
    pub scene_file: String,
    /// [`fingerprint`] of the model the run was built from: the scene text
    /// alone does not cover the shape and mesh files it names.
    pub fingerprint: u64,
    pub saved: Saved,
    pub driver: D,
}

/// A hash of everything in a compiled model (particles, shapes, walls,
/// materials, settings): two models with the same fingerprint run the same.
/// CRC-32 of its printed form, with the form's length in the high bits.
pub fn fingerprint(model: &Model) -> u64 {
    struct Hash(crc32fast::Hasher, u64);
    impl std::fmt::Write for Hash {
        fn write_str(&mut self, s: &str) -> std::fmt::Result {
            self.0.update(s.as_bytes());
            self.1 += s.len() as u64;
            Ok(())
        }
    }
    let mut h = Hash(crc32fast::Hasher::new(), 0);
    let _ = write!(h, "{model:?}");
    (h.1 << 32) ^ h.0.finalize() as u64
}

/// Writes `checkpoint` as `dir/checkpoint.dem`, keeping the one it replaces
/// as `dir/checkpoint.prev.dem`. Returns the bytes written.
pub fn write<D: Serialize>(dir: &Path, checkpoint: &Checkpoint<D>) -> std::io::Result<u64> {
    let payload = postcard::to_stdvec(checkpoint).map_err(std::io::Error::other)?;
    let mut bytes = Vec::with_capacity(HEADER + payload.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    bytes.extend_from_slice(&payload);
    let (newest, previous, beside) = (
        dir.join(NEWEST),
        dir.join(PREVIOUS),
        dir.join("checkpoint.dem.writing"),
    );
    {
        let mut f = std::fs::File::create(&beside)?;
        f.write_all(&bytes)?;
        f.sync_all()?;
    }
    // From here on a complete checkpoint is always under one of the two
    // names: between the renames the previous one is.
    if newest.exists() {
        std::fs::rename(&newest, &previous)?;
    }
    std::fs::rename(&beside, &newest)?;
    // The renames themselves reach the disk with the folder's metadata.
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(bytes.len() as u64)
}

/// The checkpoint to resume from in `path`: the file itself, or in a folder
/// its newest checkpoint (the previous one where a kill fell between the
/// renames of a write).
pub fn locate(path: &Path) -> Result<PathBuf, SceneError> {
    if !path.is_dir() {
        return Ok(path.to_path_buf());
    }
    [NEWEST, PREVIOUS]
        .iter()
        .map(|name| path.join(name))
        .find(|p| p.is_file())
        .ok_or_else(|| {
            SceneError::new(
                path.display().to_string(),
                format!("holds no checkpoint ({NEWEST} or {PREVIOUS})"),
                "give the output folder of a run that saved checkpoints",
            )
        })
}

/// Reads and checks a checkpoint file whole before decoding any of it.
pub fn read<D: DeserializeOwned>(path: &Path) -> Result<Checkpoint<D>, SceneError> {
    let shown = path.display().to_string();
    let refuse = |problem: String, fix: &str| Err(SceneError::new(&shown, problem, fix));
    let older = "resume from the checkpoint before it (checkpoint.prev.dem in the same folder) \
                 or start the run again";
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) => return refuse(format!("cannot be read: {e}"), "check the path"),
    };
    if !meta.is_file() {
        return refuse(
            "is not a regular file".into(),
            "give a checkpoint file or a run folder",
        );
    }
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => return refuse(format!("cannot be read: {e}"), "check its permissions"),
    };
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return refuse(
            "is not a checkpoint file (its first bytes are not a checkpoint's)".into(),
            "give a checkpoint.dem written by `checkpoint::write`",
        );
    }
    let word = |at: usize, n: usize| -> u64 {
        let mut b = [0u8; 8];
        b[..n].copy_from_slice(&bytes[at..at + n]);
        u64::from_le_bytes(b)
    };
    let version = word(8, 4) as u32;
    if version != FORMAT_VERSION {
        return refuse(
            format!("is in checkpoint format {version}; this build reads format {FORMAT_VERSION}"),
            "resume it with the build that wrote it, or start the run again",
        );
    }
    let (length, crc) = (word(12, 8), word(20, 4) as u32);
    let payload = &bytes[HEADER..];
    if payload.len() as u64 != length {
        return refuse(
            format!(
                "is truncated or padded: {} bytes of payload where its header says {length}",
                payload.len()
            ),
            older,
        );
    }
    if crc32fast::hash(payload) != crc {
        return refuse(
            "is damaged: its checksum does not match its contents".into(),
            older,
        );
    }
    postcard::from_bytes(payload).or_else(|e| {
        refuse(
            format!("has a checksum that matches but contents that cannot be decoded ({e})"),
            "it was written by another tool or build: start the run again",
        )
    })
}

/// Checks that `checkpoint` belongs to `model`, the model rebuilt from its
/// scene text: the same fingerprint, so that shape and mesh files are
/// unchanged too.
pub fn check_model<D>(
    checkpoint: &Checkpoint<D>,
    model: &Model,
    path: &Path,
) -> Result<(), SceneError> {
    if fingerprint(model) == checkpoint.fingerprint {
        return Ok(());
    }
    Err(SceneError::new(
        path.display().to_string(),
        format!(
            "belongs to another model than the one its scene {} builds now: \
             a file the scene names (a shape or mesh) has changed since the run started",
            checkpoint.scene_file
        ),
        "restore the files as they were when the run started, or start the run again",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::Summary;

    fn sample() -> Checkpoint<Vec<u64>> {
        Checkpoint {
            scene_text: "Scene(...)".into(),
            scene_file: "a.ron".into(),
            fingerprint: 7,
            saved: Saved {
                kind: "cpu-f64".into(),
                summary: Summary {
                    time: 0.1 + 0.2,
                    ..Summary::default()
                },
                discharges: vec![],
                warnings: vec![],
                exact: vec![1, 2, 3],
            },
            driver: vec![u64::MAX, 0],
        }
    }

    fn folder(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("dem-ckpt-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_checkpoint_reads_back_to_the_same_bits_and_keeps_the_one_before() {
        let d = folder("round");
        let mut c = sample();
        write(&d, &c).unwrap();
        c.fingerprint = 8;
        write(&d, &c).unwrap();
        let newest: Checkpoint<Vec<u64>> = read(&locate(&d).unwrap()).unwrap();
        assert_eq!(newest, c);
        assert_eq!(
            newest.saved.summary.time.to_bits(),
            (0.1f64 + 0.2).to_bits()
        );
        let previous: Checkpoint<Vec<u64>> = read(&d.join(PREVIOUS)).unwrap();
        assert_eq!(previous.fingerprint, 7);
        // A kill between the two renames leaves only the previous one.
        std::fs::remove_file(d.join(NEWEST)).unwrap();
        assert_eq!(locate(&d).unwrap(), d.join(PREVIOUS));
    }

    #[test]
    fn every_truncation_and_every_flipped_byte_is_refused() {
        let d = folder("damage");
        write(&d, &sample()).unwrap();
        let good = std::fs::read(d.join(NEWEST)).unwrap();
        let bad = d.join("bad.dem");
        for cut in 0..good.len() {
            std::fs::write(&bad, &good[..cut]).unwrap();
            let e = read::<Vec<u64>>(&bad).unwrap_err().to_string();
            assert!(e.contains("bad.dem"), "{e}");
        }
        for at in 0..good.len() {
            let mut b = good.clone();
            b[at] ^= 0x10;
            std::fs::write(&bad, &b).unwrap();
            assert!(
                read::<Vec<u64>>(&bad).is_err(),
                "flip at byte {at} accepted"
            );
        }
    }

    #[test]
    fn another_version_is_named() {
        let d = folder("version");
        write(&d, &sample()).unwrap();
        let mut b = std::fs::read(d.join(NEWEST)).unwrap();
        b[8] = 9;
        std::fs::write(d.join(NEWEST), &b).unwrap();
        let e = read::<Vec<u64>>(&d.join(NEWEST)).unwrap_err().to_string();
        assert!(
            e.contains("format 9") && e.contains(&format!("format {FORMAT_VERSION}")),
            "{e}"
        );
    }
}
