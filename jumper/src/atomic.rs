//! Files replaced atomically: every file the program writes (settings, the
//! time series, plots) is written to a temporary file next to it, flushed
//! to disk and renamed over the old one, so a crash or a full disk never
//! leaves a half-written file, and on any error the old file is as it was.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Writes `bytes` to `path` atomically (see [`write_with`]), through the
/// temporary file's own handle.
pub fn write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    replace(path, |_, file| {
        file.write_all(bytes)?;
        file.sync_all()
    })
}

/// Lets `write` produce the file at a temporary path next to `path` (in the
/// same directory, so the rename cannot cross file systems; with the same
/// extension, which some encoders read), then flushes it to disk, gives it
/// the old file's permissions and renames it over `path`'s
/// [`target`]. The temporary file is removed on any error, and the old file
/// keeps its content.
pub fn write_with(path: &Path, write: impl FnOnce(&Path) -> io::Result<()>) -> io::Result<()> {
    replace(path, |tmp, _| {
        write(tmp)?;
        // The encoder wrote by the path: flush what it wrote through a
        // handle that may write (syncing needs one on some systems).
        fs::OpenOptions::new().write(true).open(tmp)?.sync_all()
    })
}

/// The temporary file made, filled and flushed by `fill`, its permissions
/// set to the old file's, then renamed over `path`'s [`target`]; removed on
/// any error.
fn replace(
    path: &Path,
    fill: impl FnOnce(&Path, &mut fs::File) -> io::Result<()>,
) -> io::Result<()> {
    let path = &target(path)?;
    let (tmp, mut file) = create_temp(path)?;
    let result = (|| {
        fill(&tmp, &mut file)?;
        drop(file);
        // Keep the old file's permissions (a fresh file gets the umask's),
        // after the writes.
        if let Ok(meta) = fs::metadata(path) {
            fs::set_permissions(&tmp, meta.permissions())?;
        }
        fs::rename(&tmp, path)
    })();
    match result {
        Ok(()) => {
            sync_dir(&folder(path));
            Ok(())
        }
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Checks, before a long run, that `path` can be written the way [`write()`]
/// writes it: that it is a file or not there yet, and that a temporary file
/// can be created (and is removed again) next to it.
pub fn check_writable(path: &Path) -> io::Result<()> {
    let (tmp, _) = create_temp(&target(path)?)?;
    fs::remove_file(&tmp)
}

/// Makes the folder `path` is to be written in, and the folders above it,
/// if missing: `jumper optimize -o runs/best.toml` makes `runs` as
/// `jumper simulate --out runs` does.
pub fn create_folder_of(path: &Path) -> io::Result<()> {
    // A path that is no file (a folder, a loop of links) is the save's
    // error to report, with its own words.
    match target(path) {
        Ok(target) => fs::create_dir_all(folder(&target)),
        Err(_) => Ok(()),
    }
}

/// The file an atomic save replaces for `path`: the file a symbolic link
/// points to (renaming over the link would replace the link with a
/// regular file and leave its target as it was), or `path` itself. Not a
/// directory, device or pipe: renaming over one would replace it (as root,
/// `/dev/null` with a regular file); not a read-only file. A hard link still parts from its other
/// names, as with every editor that saves by renaming.
pub fn target(path: &Path) -> io::Result<PathBuf> {
    let target = follow_links(path)?;
    match fs::metadata(&target) {
        Ok(meta) if !meta.is_file() => Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            if meta.is_dir() {
                "is a directory, not a file"
            } else {
                "is not a regular file (a device or pipe): not replaced"
            },
        )),
        // A rename would go round the protection someone put on it (and
        // as root it would always succeed): as an editor does, refuse.
        Ok(meta) if meta.permissions().readonly() => Err(io::Error::new(
            io::ErrorKind::PermissionDenied,
            "is read-only: not replaced (make it writable to save over it)",
        )),
        _ => Ok(target),
    }
}

/// Most links followed before a save gives up (as the kernel's ELOOP).
const MAX_LINKS: usize = 40;

/// `path` with every symbolic link followed, one at a time (each relative
/// to its own folder), to the file at the end of the chain, which need not
/// exist yet (a link to a file not made): a loop is an error, not a link
/// replaced by a regular file.
fn follow_links(path: &Path) -> io::Result<PathBuf> {
    let mut at = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match fs::symlink_metadata(&at) {
            Ok(meta) if meta.file_type().is_symlink() => {
                let link = fs::read_link(&at)?;
                at = match at.parent() {
                    Some(dir) => dir.join(link),
                    None => link,
                };
            }
            _ => return Ok(at),
        }
    }
    Err(io::Error::other(format!(
        "more than {MAX_LINKS} symbolic links in a row (a loop?): not saved"
    )))
}

/// The folder `path` is in (`.` for a bare file name).
fn folder(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Distinguishes temporary files of concurrent saves within one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Creates a fresh, empty temporary file next to `path`, named after it and
/// ending in its extension (`.task9.toml.1234.0.tmp.toml`), and returns its
/// path and handle. Never an existing file: a leftover of a crashed process
/// with the same id is left alone and another name tried.
fn create_temp(path: &Path) -> io::Result<(PathBuf, fs::File)> {
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "the path names no file"))?
        .to_string_lossy()
        .into_owned();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    let dir = folder(path);
    let mut last_error = None;
    for _ in 0..8 {
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.{}.{n}.tmp{ext}", std::process::id()));
        match fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(file) => return Ok((tmp, file)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last_error = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last_error.unwrap_or_else(|| io::Error::other("no free temporary file name")))
}

/// Makes the rename durable where the platform allows (best effort: the file
/// itself is already on disk, and some file systems refuse to sync a directory).
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = fs::File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The names in `dir`, sorted (to see that no temporary is left).
    pub(crate) fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    /// A writer that fails half-way leaves the old file as it was and no
    /// temporary file behind; one that succeeds replaces it, keeping its
    /// permissions, and the temporary it wrote had the file's extension.
    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().to_path_buf();
        let path = dir.join("plot.png");
        fs::write(&path, b"old").unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            fs::set_permissions(&path, fs::Permissions::from_mode(0o640)).unwrap();
        }
        let e = write_with(&path, |tmp| {
            fs::write(tmp, b"half")?;
            Err(io::Error::other("the encoder gave up"))
        })
        .unwrap_err();
        assert_eq!(e.to_string(), "the encoder gave up");
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert_eq!(entries(&dir), ["plot.png"]);

        let mut seen = None;
        write_with(&path, |tmp| {
            seen = tmp.extension().map(|e| e.to_string_lossy().into_owned());
            fs::write(tmp, b"new")
        })
        .unwrap();
        assert_eq!(seen.as_deref(), Some("png"));
        assert_eq!(fs::read(&path).unwrap(), b"new");
        assert_eq!(entries(&dir), ["plot.png"]);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = fs::metadata(&path).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o640);
        }
        write(&path, b"bytes").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"bytes");
        assert_eq!(entries(&dir), ["plot.png"]);
    }

    /// `check_writable` leaves nothing behind; a folder is no file to
    /// replace, and a missing folder is made by `create_folder_of`.
    #[test]
    fn checks_and_folders() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().to_path_buf();
        let path = dir.join("best.toml");
        check_writable(&path).unwrap();
        assert!(entries(&dir).is_empty());
        assert!(check_writable(&dir).is_err());
        assert!(write(&dir, b"x").is_err());
        let deep = dir.join("a").join("b").join("best.toml");
        create_folder_of(&deep).unwrap();
        write(&deep, b"x").unwrap();
        assert_eq!(fs::read(&deep).unwrap(), b"x");
    }

    /// A read-only file is not replaced (a rename would go round its
    /// protection, and as root always succeed), and nothing is left behind;
    /// made writable again, it is saved over.
    #[test]
    fn a_read_only_file_is_not_replaced() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().to_path_buf();
        let path = dir.join("mine.toml");
        fs::write(&path, b"kept").unwrap();
        let mut permissions = fs::metadata(&path).unwrap().permissions();
        permissions.set_readonly(true);
        fs::set_permissions(&path, permissions.clone()).unwrap();
        let e = write(&path, b"new").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::PermissionDenied);
        assert!(e.to_string().contains("read-only"), "{e}");
        assert!(check_writable(&path).is_err());
        assert_eq!(fs::read(&path).unwrap(), b"kept");
        assert_eq!(entries(&dir), ["mine.toml"]);
        #[allow(clippy::permissions_set_readonly_false)]
        permissions.set_readonly(false);
        fs::set_permissions(&path, permissions).unwrap();
        write(&path, b"new").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
    }
}
