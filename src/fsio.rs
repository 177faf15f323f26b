//! File writes that never leave a half-written file under the final name, and survive a power
//! loss once they have returned; and reads with a size cap ([`read_capped`]).
//!
//! Every file rocs writes goes through [`write_atomic`] (bytes in memory) or
//! [`write_atomic_with`] (an encoder that writes to a path itself, such as the PNG backend):
//!
//! 1. the bytes go to a temporary file in the **same directory** (so that the rename cannot
//!    cross file systems), named deterministically from the final name, the host and the
//!    process: `.rocs-tmp~<host>~<pid>~<file name>` (it keeps the final name's extension,
//!    which some encoders read to choose the format);
//! 2. the temporary file is synced (`fsync`), then renamed over the final name (atomic on
//!    POSIX: a reader sees the old file or the new one, never a mix);
//! 3. the directory is synced, so that the rename itself is on disk when the call returns.
//!
//! A process killed between 1 and 2 leaves its temporary file behind. The first write of a
//! process into a directory removes such leftovers ([`remove_stale_temporaries`]), but only
//! ours (the `.rocs-tmp~` prefix) and only stale ones: written on this host by a process that
//! is no longer running. A temporary file of a live process, or of another host sharing the
//! directory (a cluster file system), is never touched.

use std::collections::HashSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Prefix of every temporary file name.
const TMP_PREFIX: &str = ".rocs-tmp~";

/// Why a folder cannot receive a command's outputs ([`check_output_folder`]).
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum OutputFolderError {
    /// The path exists and is not a folder.
    #[error("--out {0}: exists and is not a folder (give a folder, new or existing)")]
    NotAFolder(PathBuf),
    /// A parent of the path exists and is not a folder, so the folder cannot be created.
    #[error("--out {0}: cannot be created, its parent {1} is not a folder")]
    ParentNotAFolder(PathBuf, PathBuf),
    /// A file the command writes exists as a folder.
    #[error(
        "{0}: this command writes a file of that name, and a folder is there (move or rename it)"
    )]
    FolderInTheWay(PathBuf),
    /// A file to write (`--json FILE`) is a folder, or names none (`.`, `..`, an empty path).
    #[error("{option} {}: is a folder, not a file name (give the path of a file to write)", .path.display())]
    NotAFile {
        /// The option that names the file.
        option: String,
        /// The path given.
        path: PathBuf,
    },
    /// A parent of a file to write exists and is not a folder, so the file cannot be created.
    #[error("{option} {}: cannot be created, its parent {} is not a folder", .path.display(), .parent.display())]
    FileParentNotAFolder {
        /// The option that names the file.
        option: String,
        /// The path given.
        path: PathBuf,
        /// The parent that is not a folder.
        parent: PathBuf,
    },
}

/// Checks, before any work and without writing anything, that `dir` can receive a command's
/// outputs: it is a folder, or it does not exist and its nearest existing parent is a folder.
/// Why before: the outputs are written after the simulations, and a run of minutes should not
/// fail on its last step for a mistyped `--out`.
pub fn check_output_folder(dir: &Path) -> Result<(), OutputFolderError> {
    if dir.exists() {
        return if dir.is_dir() {
            Ok(())
        } else {
            Err(OutputFolderError::NotAFolder(dir.to_path_buf()))
        };
    }
    match blocking_parent(dir) {
        Some(parent) => Err(OutputFolderError::ParentNotAFolder(
            dir.to_path_buf(),
            parent.to_path_buf(),
        )),
        None => Ok(()),
    }
}

/// The nearest existing parent of `path` when it is not a folder (so that `path` cannot be
/// created under it).
fn blocking_parent(path: &Path) -> Option<&Path> {
    path.ancestors()
        .skip(1)
        .find(|a| a.exists())
        .filter(|parent| !parent.is_dir())
}

/// Checks, before any run and writing nothing, that `dir` can receive a command's `files`
/// (the paths it will write in `dir`, e.g. `output::simulate::files`): [`check_output_folder`]
/// for `dir`, and that none of `files` exists as a folder, which a file cannot replace.
pub fn check_output_files(dir: &Path, files: &[PathBuf]) -> Result<(), OutputFolderError> {
    check_output_folder(dir)?;
    // (`is_dir` follows a symbolic link; a device or a pipe is written through.)
    match files.iter().find(|f| f.is_dir()) {
        Some(f) => Err(OutputFolderError::FolderInTheWay(f.clone())),
        None => Ok(()),
    }
}

/// Checks, before any work and without writing anything, that the file `path` named by the
/// command-line option `option` (e.g. `--json`) can be written by [`write_atomic`]: it names a
/// file (not a folder, `.` or `..`), and its nearest existing parent is a folder (missing
/// folders are created).
pub fn check_output_file(option: &str, path: &Path) -> Result<(), OutputFolderError> {
    let not_a_file = || OutputFolderError::NotAFile {
        option: option.to_string(),
        path: path.to_path_buf(),
    };
    if path.is_dir() || path.file_name().is_none() {
        return Err(not_a_file());
    }
    match blocking_parent(path) {
        Some(parent) => Err(OutputFolderError::FileParentNotAFolder {
            option: option.to_string(),
            path: path.to_path_buf(),
            parent: parent.to_path_buf(),
        }),
        None => Ok(()),
    }
}

/// Writes `bytes` to `path` atomically and durably (see the module documentation). The
/// directory is created if needed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |tmp| {
        let mut f = std::fs::File::create(tmp)?;
        f.write_all(bytes)
    })
    .map_err(WriteWithError::into_io)
}

/// Failure of [`write_atomic_with`]: the encoder's own error, or the file system's.
#[derive(Debug, thiserror::Error)]
pub enum WriteWithError<E> {
    /// The encoder failed (nothing was renamed; the temporary file was removed).
    #[error("{0}")]
    Write(E),
    /// Creating the directory, syncing or renaming failed.
    #[error("{0}")]
    Io(std::io::Error),
}

impl WriteWithError<std::io::Error> {
    /// The I/O error, whichever step failed.
    pub fn into_io(self) -> std::io::Error {
        match self {
            WriteWithError::Write(e) | WriteWithError::Io(e) => e,
        }
    }
}

/// Like [`write_atomic`], for an encoder that writes the file itself: `write` receives the
/// temporary path (which ends with `path`'s file name, extension included) and must create
/// the file there. rocs then syncs it, renames it over `path` and syncs the directory. On any
/// failure the temporary file is removed and `path` is untouched.
pub fn write_atomic_with<E>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), WriteWithError<E>> {
    let (target, replaceable) = resolve_target(path).map_err(WriteWithError::Io)?;
    if !replaceable {
        return write_through(&target, write);
    }
    let path = target.as_path();
    let dir = parent_dir(path);
    create_dir_durable(dir).map_err(WriteWithError::Io)?;
    // Cleaning is a courtesy: a directory we cannot list must not stop the write.
    let _ = clean_once(dir);
    let tmp = temporary_path(path);
    let result = write(&tmp).map_err(WriteWithError::Write).and_then(|()| {
        (|| {
            std::fs::OpenOptions::new()
                .write(true)
                .open(&tmp)?
                .sync_all()?;
            std::fs::rename(&tmp, path)?;
            sync_dir(dir)
        })()
        .map_err(WriteWithError::Io)
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Most bytes rocs reads from a case or space file (64 MiB). Such a file is text a person
/// writes; the cap makes a path such as `/dev/zero` an error instead of filling the memory.
pub const MAX_CASE_FILE_BYTES: u64 = 64 << 20;

/// Most bytes rocs reads from a measured file, a wire profile or a line test's record, after
/// decompression (512 MiB: about 20 million CSV rows).
pub const MAX_MEASURED_FILE_BYTES: u64 = 512 << 20;

/// A sentence for an error about a CSV file whose first line is `header`, when that line looks
/// separated by `;` or a tab rather than commas (a spreadsheet's export in a locale with a
/// decimal comma): rocs reads commas only, and guessing another separator would also mean
/// guessing the decimal mark. Empty otherwise.
pub fn csv_separator_hint(header: &str) -> String {
    let other = [(';', "';'"), ('\t', "tabs")]
        .into_iter()
        .find(|(c, _)| !header.contains(',') && header.contains(*c));
    match other {
        Some((_, name)) => format!(
            " (its header is separated by {name}: rocs reads comma-separated values with '.' \
as the decimal mark; export the file that way)"
        ),
        None => String::new(),
    }
}

/// Reads `reader` to its end, or fails once it has given more than `limit` bytes (an
/// `InvalidData` error that states the limit). Not a check of the file's size beforehand:
/// a pipe or a device has none, and a user may give `<(zcat record.csv.gz)`.
pub fn read_capped(reader: impl std::io::Read, limit: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    reader.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "more than {} MiB, the most rocs reads from such a file",
                limit >> 20
            ),
        ));
    }
    Ok(bytes)
}

/// [`read_capped`] of the file at `path`, as UTF-8 text.
pub fn read_text_capped(path: &Path, limit: u64) -> std::io::Result<String> {
    let bytes = read_capped(std::fs::File::open(path)?, limit)?;
    String::from_utf8(bytes).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text ({e})"),
        )
    })
}

/// Where a write to `path` goes, and whether the atomic rename may replace it there: a
/// symbolic link's target (the link stays a link; the rename replaced the link itself), `true`
/// for a regular file or nothing yet, `false` for a device or a pipe, which is written through
/// (the rename replaced `/dev/full` with a regular file when run as root). A folder is an error.
fn resolve_target(path: &Path) -> std::io::Result<(PathBuf, bool)> {
    use std::io::ErrorKind::NotFound;
    let link = match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == NotFound => return Ok((path.to_path_buf(), true)),
        Err(e) => return Err(e),
        Ok(m) => m.file_type().is_symlink(),
    };
    let target = if !link {
        path.to_path_buf()
    } else {
        match std::fs::canonicalize(path) {
            Ok(t) => t,
            // A dangling link: create its target (one level, relative to the link's folder).
            Err(_) => parent_dir(path).join(std::fs::read_link(path)?),
        }
    };
    match std::fs::metadata(&target) {
        Err(e) if e.kind() == NotFound => Ok((target, true)),
        Err(e) => Err(e),
        Ok(m) if m.is_file() => Ok((target, true)),
        Ok(m) if m.is_dir() => Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{}: is a folder, not a file", path.display()),
        )),
        Ok(_) => Ok((target, false)),
    }
}

/// [`write_atomic_with`] into a device or a pipe: the encoder writes a temporary file in the
/// system's temporary folder, which is then copied into `target` and removed.
fn write_through<E>(
    target: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), WriteWithError<E>> {
    let name = target.file_name().unwrap_or(std::ffi::OsStr::new("out"));
    let tmp = std::env::temp_dir().join(format!(
        "{TMP_PREFIX}{}~{}",
        std::process::id(),
        name.to_string_lossy()
    ));
    let result = write(&tmp).map_err(WriteWithError::Write).and_then(|()| {
        (|| {
            let mut from = std::fs::File::open(&tmp)?;
            let mut to = std::fs::OpenOptions::new().write(true).open(target)?;
            std::io::copy(&mut from, &mut to)?;
            to.flush()
        })()
        .map_err(WriteWithError::Io)
    });
    let _ = std::fs::remove_file(&tmp);
    result
}

/// The directory holding `path` (`.` for a bare file name).
fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Creates `dir` (and its parents) if missing, and syncs the parent of each directory created,
/// so that a durable file inside it is reachable after a power loss.
pub fn create_dir_durable(dir: &Path) -> std::io::Result<()> {
    if dir.is_dir() {
        return Ok(());
    }
    if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
        create_dir_durable(parent)?;
    }
    match std::fs::create_dir(dir) {
        Ok(()) => sync_dir(parent_dir(dir)),
        // Created meanwhile by another thread or process: fine.
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && dir.is_dir() => Ok(()),
        Err(e) => Err(e),
    }
}

/// Syncs a directory, making the creations, renames and removals in it durable. A no-op
/// where directories cannot be opened as files (not Unix).
pub fn sync_dir(dir: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        std::fs::File::open(dir)?.sync_all()
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
        Ok(())
    }
}

/// The name of this host, reduced to characters that are safe in a file name.
fn host() -> &'static str {
    static HOST: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    HOST.get_or_init(|| {
        let raw = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .or_else(|_| std::fs::read_to_string("/etc/hostname"))
            .unwrap_or_default();
        let clean: String = raw
            .trim()
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        if clean.is_empty() {
            "localhost".into()
        } else {
            clean
        }
    })
}

/// The temporary file [`write_atomic`] uses for `path` in this process:
/// `<dir>/.rocs-tmp~<host>~<pid>~<file name>`.
pub fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "unnamed".into(), |n| n.to_string_lossy().into_owned());
    parent_dir(path).join(format!(
        "{TMP_PREFIX}{}~{}~{name}",
        host(),
        std::process::id()
    ))
}

/// Whether a process with this id runs on this host. `None` when it cannot be known (no
/// `/proc`): then nothing is considered stale.
fn process_alive(pid: u32) -> Option<bool> {
    let proc_root = Path::new("/proc");
    if !proc_root.join("self").exists() {
        return None;
    }
    Some(proc_root.join(pid.to_string()).exists())
}

/// Removes the temporary files left in `dir` by rocs processes of this host that are no longer
/// running (killed between writing and renaming), and returns their paths. Files of running
/// processes, of other hosts, and every file without the `.rocs-tmp~` prefix are left alone.
pub fn remove_stale_temporaries(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut removed = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some(rest) = name.strip_prefix(TMP_PREFIX) else {
            continue;
        };
        let mut parts = rest.splitn(3, '~');
        let (Some(h), Some(pid), Some(_final_name)) = (parts.next(), parts.next(), parts.next())
        else {
            continue;
        };
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        if h != host() || pid == std::process::id() || process_alive(pid) != Some(false) {
            continue;
        }
        if entry.file_type().is_ok_and(|t| t.is_file()) {
            let path = entry.path();
            match std::fs::remove_file(&path) {
                Ok(()) => removed.push(path),
                // Removed meanwhile by another process cleaning the same directory.
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(e),
            }
        }
    }
    Ok(removed)
}

/// Runs [`remove_stale_temporaries`] on `dir` the first time this process writes there.
fn clean_once(dir: &Path) -> std::io::Result<()> {
    static CLEANED: Mutex<Option<HashSet<PathBuf>>> = Mutex::new(None);
    let key = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
    {
        let mut cleaned = CLEANED.lock().unwrap_or_else(|p| p.into_inner());
        if !cleaned.get_or_insert_with(HashSet::new).insert(key) {
            return Ok(());
        }
    }
    remove_stale_temporaries(dir).map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("rocs-fsio-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn temporary_names_are_deterministic_and_keep_the_extension() {
        let p = Path::new("out/plots/force.png");
        let t = temporary_path(p);
        assert_eq!(t, temporary_path(p));
        assert_eq!(t.parent(), p.parent());
        let name = t.file_name().unwrap().to_str().unwrap();
        assert!(
            name.starts_with(".rocs-tmp~") && name.ends_with("~force.png"),
            "{name}"
        );
        assert!(name.contains(&format!("~{}~", std::process::id())));
    }

    #[cfg(unix)]
    #[test]
    fn writes_go_through_links_and_into_pipes_never_replacing_them() {
        use std::os::unix::fs::{symlink, FileTypeExt};
        // The CLI audit of session 14: `--json /dev/full` as root replaced the device with a
        // regular file, and `--json link.json` the link with a file, its target unchanged.
        let dir = scratch("links");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("real.txt"), b"old").unwrap();
        symlink("real.txt", dir.join("link.json")).unwrap();
        write_atomic(&dir.join("link.json"), b"new").unwrap();
        assert!(std::fs::symlink_metadata(dir.join("link.json"))
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(std::fs::read(dir.join("real.txt")).unwrap(), b"new");
        // A dangling link: its target is created.
        symlink("missing.txt", dir.join("dangling.json")).unwrap();
        write_atomic(&dir.join("dangling.json"), b"made").unwrap();
        assert_eq!(std::fs::read(dir.join("missing.txt")).unwrap(), b"made");
        // A pipe is written into (an encoder's file too), and stays a pipe.
        let fifo = dir.join("pipe.json");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let reader = {
                let fifo = fifo.clone();
                std::thread::spawn(move || std::fs::read(fifo).unwrap())
            };
            write_atomic_with(&fifo, |tmp| std::fs::write(tmp, b"through")).unwrap();
            assert_eq!(reader.join().unwrap(), b"through");
            let kind = std::fs::symlink_metadata(&fifo).unwrap().file_type();
            assert!(kind.is_fifo());
        }
        // A folder is an error, and stays a folder.
        std::fs::create_dir(dir.join("sub.json")).unwrap();
        let err = write_atomic(&dir.join("sub.json"), b"x").unwrap_err();
        assert!(err.to_string().contains("is a folder"), "{err}");
        assert!(dir.join("sub.json").is_dir());
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .filter(|n| n.to_string_lossy().starts_with(TMP_PREFIX))
            .collect();
        assert!(left.is_empty(), "{left:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn write_atomic_with_keeps_the_old_file_when_the_encoder_fails() {
        let dir = scratch("encoder");
        let path = dir.join("a.png");
        write_atomic(&path, b"old").unwrap();
        let err = write_atomic_with(&path, |tmp| {
            std::fs::write(tmp, b"half")?;
            Err::<(), _>(std::io::Error::other("encoder broke"))
        })
        .unwrap_err();
        assert!(matches!(err, WriteWithError::Write(_)));
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            1,
            "no temporary left"
        );
        write_atomic_with(&path, |tmp| std::fs::write(tmp, b"new")).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// `modes --json .` used to compute and print, then fail on the write with exit 1.
    #[test]
    fn an_output_file_is_checked_without_writing() {
        let dir = scratch("out_file_check");
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("afile");
        std::fs::write(&file, "x").unwrap();
        assert_eq!(check_output_file("--json", &file), Ok(()));
        assert_eq!(check_output_file("--json", &dir.join("new/m.json")), Ok(()));
        assert!(!dir.join("new").exists(), "nothing created");
        for not_a_file in [
            dir.clone(),
            PathBuf::from("."),
            dir.join(".."),
            PathBuf::new(),
        ] {
            assert_eq!(
                check_output_file("--json", &not_a_file),
                Err(OutputFolderError::NotAFile {
                    option: "--json".into(),
                    path: not_a_file.clone()
                }),
                "{}",
                not_a_file.display()
            );
        }
        let e = check_output_file("--json", Path::new(".")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "--json .: is a folder, not a file name (give the path of a file to write)"
        );
        assert_eq!(
            check_output_file("--json", &file.join("m.json")),
            Err(OutputFolderError::FileParentNotAFolder {
                option: "--json".into(),
                path: file.join("m.json"),
                parent: file.clone()
            })
        );
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn output_folders_are_checked_without_writing() {
        let dir = std::env::temp_dir().join(format!("rocs_out_check_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("afile");
        std::fs::write(&file, "x").unwrap();
        assert_eq!(check_output_folder(&dir), Ok(()));
        assert_eq!(check_output_folder(&dir.join("new/deeper")), Ok(()));
        assert!(!dir.join("new").exists(), "nothing created");
        assert_eq!(
            check_output_folder(&file),
            Err(OutputFolderError::NotAFolder(file.clone()))
        );
        assert_eq!(
            check_output_folder(&file.join("sub")),
            Err(OutputFolderError::ParentNotAFolder(
                file.join("sub"),
                file.clone()
            ))
        );
        let in_the_way = dir.join("histogram_120.csv");
        std::fs::create_dir(&in_the_way).unwrap();
        let files = [file.clone(), in_the_way.clone()];
        assert_eq!(check_output_files(&dir, &files[..1]), Ok(()));
        assert_eq!(
            check_output_files(&dir, &files),
            Err(OutputFolderError::FolderInTheWay(in_the_way))
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn r10_6_stale_temporaries_of_dead_processes_are_removed_and_no_others() {
        let dir = scratch("stale");
        std::fs::create_dir_all(&dir).unwrap();
        // A process that has exited: its id is free (until reused, which only keeps its file).
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let h = host();
        let stale = dir.join(format!(".rocs-tmp~{h}~{dead}~summary.json"));
        let live = dir.join(format!(".rocs-tmp~{h}~1~summary.json")); // pid 1 always runs
        let mine = temporary_path(&dir.join("x.csv"));
        let other_host = dir.join(format!(".rocs-tmp~not-{h}~{dead}~summary.json"));
        let foreign = dir.join("summary.json.tmp123"); // not ours
        let user = dir.join("notes.txt");
        for f in [&stale, &live, &mine, &other_host, &foreign, &user] {
            std::fs::write(f, b"x").unwrap();
        }
        let removed = remove_stale_temporaries(&dir).unwrap();
        assert_eq!(removed, vec![stale.clone()]);
        assert!(!stale.exists());
        for f in [&live, &mine, &other_host, &foreign, &user] {
            assert!(f.exists(), "{} must be kept", f.display());
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
