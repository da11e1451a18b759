//! Reading and writing the user's files safely: configuration files are read up to a size limit
//! with a clear error, and every output is written through a temporary name beside it and
//! renamed when complete, so a file is whole or absent (a full disk or a failure halfway leaves
//! the earlier file, or none, never a truncated one).

use aaubot_core::limits::MAX_CONFIG_FILE_BYTES;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// Reads a configuration file (JSON model, gait, preset) of at most
/// [`MAX_CONFIG_FILE_BYTES`]; the error names the file and says why.
pub fn read_config(path: &str) -> Result<String, String> {
    if path.is_empty() {
        return Err("an empty file name".into());
    }
    let file = std::fs::File::open(path).map_err(|e| format!("{path}: cannot read: {e}"))?;
    let meta = file
        .metadata()
        .map_err(|e| format!("{path}: cannot read: {e}"))?;
    if meta.is_dir() {
        return Err(format!("{path}: is a directory, not a file"));
    }
    let mut text = String::new();
    // Read one byte past the limit: a file that grows while read, or a pipe, is caught too.
    file.take(MAX_CONFIG_FILE_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(|e| format!("{path}: cannot read: {e}"))?;
    if text.len() as u64 > MAX_CONFIG_FILE_BYTES {
        return Err(format!(
            "{path}: larger than {} MiB (limits::MAX_CONFIG_FILE_BYTES): not a configuration file",
            MAX_CONFIG_FILE_BYTES >> 20
        ));
    }
    Ok(text)
}

/// The temporary name an output is written under: `.NAME.partial` beside it.
fn partial_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.partial"))
}

/// Checks an output path before any work: not empty, not a directory.
pub fn check_output(path: &str) -> Result<(), String> {
    if path.is_empty() {
        return Err("an empty output path".into());
    }
    if Path::new(path).is_dir() {
        return Err(format!("{path}: is a directory; give a file name"));
    }
    Ok(())
}

/// Writes `bytes` to `path` whole or not at all: into a temporary file beside it, synced, then
/// renamed over `path`. On failure the temporary file is removed and `path` is untouched.
pub fn write_atomic(path: impl AsRef<Path>, bytes: impl AsRef<[u8]>) -> Result<(), String> {
    let (path, bytes) = (path.as_ref(), bytes.as_ref());
    if path.as_os_str().is_empty() {
        return Err("an empty output path".into());
    }
    let tmp = write_partial(path, bytes)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("{}: cannot write: {e}", path.display())
    })
}

/// Writes `bytes` whole to the temporary name of `path` (synced); returns that name. On failure
/// nothing is left behind.
fn write_partial(path: &Path, bytes: &[u8]) -> Result<PathBuf, String> {
    let tmp = partial_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    match result {
        Ok(()) => Ok(tmp),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(format!("{}: cannot write: {e}", path.display()))
        }
    }
}

/// Outputs of one command, staged: each is written to its temporary name as it is produced and
/// all are renamed into place by [`Staged::commit`]; dropped without a commit (the command
/// failed), every temporary file is removed, so a failing command leaves none of its outputs.
#[derive(Debug, Default)]
pub struct Staged {
    files: Vec<(PathBuf, PathBuf)>,
    /// Folders of files produced by code that writes whole folders, removed at the end.
    folders: Vec<(PathBuf, PathBuf)>,
    committed: bool,
}

impl Staged {
    /// Nothing staged.
    pub fn new() -> Self {
        Self::default()
    }

    /// Writes `bytes` for `path` under its temporary name.
    pub fn write(&mut self, path: &Path, bytes: &[u8]) -> Result<(), String> {
        if path.as_os_str().is_empty() {
            return Err("an empty output path".into());
        }
        let tmp = write_partial(path, bytes)?;
        self.files.push((tmp, path.to_path_buf()));
        Ok(())
    }

    /// A private folder inside `dir` (created, with `dir`) for code that writes several files
    /// at once: what it holds at [`Staged::commit`] moves into `dir`, file by file.
    pub fn folder(&mut self, dir: &Path) -> Result<PathBuf, String> {
        if dir.as_os_str().is_empty() {
            return Err("an empty output folder".into());
        }
        let tmp = dir.join(".aaubot-partial");
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp)
            .map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
        self.folders.push((tmp.clone(), dir.to_path_buf()));
        Ok(tmp)
    }

    /// Renames every staged file into place.
    pub fn commit(mut self) -> Result<(), String> {
        self.committed = true;
        let mut files = std::mem::take(&mut self.files);
        for (tmp, dir) in std::mem::take(&mut self.folders) {
            let entries = std::fs::read_dir(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
            for e in entries.flatten() {
                files.push((e.path(), dir.join(e.file_name())));
            }
            self.folders.push((tmp, dir));
        }
        for (k, (tmp, path)) in files.iter().enumerate() {
            if let Err(e) = std::fs::rename(tmp, path) {
                for (t, _) in &files[k..] {
                    let _ = std::fs::remove_file(t);
                }
                return Err(format!("{}: cannot write: {e}", path.display()));
            }
        }
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            for (tmp, _) in &self.files {
                let _ = std::fs::remove_file(tmp);
            }
        }
        for (tmp, _) in &self.folders {
            let _ = std::fs::remove_dir_all(tmp);
        }
    }
}

/// Writing a figure: [`crate::plot::Canvas`] as a PNG file, whole or not at all.
pub trait SavePng {
    /// Writes the canvas as a PNG file (atomically: no half-written file).
    fn save(&self, path: &Path) -> std::io::Result<()>;
}

impl SavePng for crate::plot::Canvas {
    fn save(&self, path: &Path) -> std::io::Result<()> {
        write_atomic(path, self.to_png()).map_err(std::io::Error::other)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("aaubot-files-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_failed_command_leaves_none_of_its_outputs() {
        let d = dir("staged");
        let a = d.join("a.csv");
        {
            let mut s = Staged::new();
            s.write(&a, b"t,x\n").unwrap();
            // A second output into a folder that does not exist fails: the command gives up.
            assert!(s.write(&d.join("missing/b.json"), b"{}").is_err());
        }
        assert!(!a.exists());
        assert_eq!(
            std::fs::read_dir(&d).unwrap().count(),
            0,
            "no temporary left"
        );
        let mut s = Staged::new();
        s.write(&a, b"t,x\n").unwrap();
        let plots = d.join("plots");
        let tmp = s.folder(&plots).unwrap();
        std::fs::write(tmp.join("fig.png"), b"png").unwrap();
        s.commit().unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"t,x\n");
        assert_eq!(std::fs::read(plots.join("fig.png")).unwrap(), b"png");
        assert_eq!(
            std::fs::read_dir(&plots).unwrap().count(),
            1,
            "the private folder is gone"
        );
    }

    #[test]
    fn atomic_writes_replace_whole_files_and_refuse_empty_paths() {
        let d = dir("atomic");
        let f = d.join("x.urdf");
        write_atomic(&f, b"old").unwrap();
        write_atomic(&f, b"new, longer").unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), b"new, longer");
        assert!(write_atomic("", b"x").is_err());
        assert!(write_atomic(d.join("no/such/dir/x"), b"x").is_err());
        assert!(check_output("").is_err());
        assert!(check_output(d.to_str().unwrap()).is_err());
    }

    #[test]
    fn configuration_files_are_read_up_to_their_limit() {
        let d = dir("config");
        let big = d.join("big.json");
        std::fs::write(&big, vec![b' '; (MAX_CONFIG_FILE_BYTES + 10) as usize]).unwrap();
        let e = read_config(big.to_str().unwrap()).unwrap_err();
        assert!(e.contains("larger than 4 MiB"), "{e}");
        assert!(
            read_config(d.to_str().unwrap())
                .unwrap_err()
                .contains("directory")
        );
        assert!(read_config("").is_err());
        let ok = d.join("ok.json");
        std::fs::write(&ok, "{}").unwrap();
        assert_eq!(read_config(ok.to_str().unwrap()).unwrap(), "{}");
    }
}
