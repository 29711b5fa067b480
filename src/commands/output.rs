//! Every output of every command goes through here.
//!
//! [`prepare`] resolves and checks each destination before any work, and refuses (exit 2, naming
//! the flag and the path) a destination that cannot work: an empty name, a name that is a
//! folder's or too long, a missing parent folder, one that cannot be written in, a closed stdout,
//! and an output that is an input or another output. Files are compared by device and inode after
//! every symbolic link is followed (so `./x`, `x`, a link to `x` and a hard link to `x` are one
//! file); a path that does not exist yet by its canonical parent folder and file name. Character
//! devices (a terminal, `/dev/null`) may be written more than once.
//!
//! How each destination is written:
//! - a regular file or a new path: to a temporary file beside it (beside the link's target for a
//!   symbolic link, whose target is replaced and the link kept), renamed into place when complete;
//! - anything else (a FIFO, a character device, `/dev/stdout`): opened and written through;
//! - `-` (and the default of commands that print): stdout.
//!
//! A failed write is exit status 1 with a message; a broken pipe ends the command quietly with
//! 141 ([`crate::stdio`]).

use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::{FileTypeExt, MetadataExt};
use std::path::{Path, PathBuf};

use tempfile::NamedTempFile;

use super::Failure;
use crate::stdio::{self, write_failure};

/// The longest file name (bytes) of the usual Linux file systems.
const NAME_MAX: usize = 255;

/// What a path is, for telling aliases apart.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Identity {
    /// An existing file: device and inode.
    Inode(u64, u64),
    /// A path that does not exist yet: its canonical folder and file name.
    Name(PathBuf),
}

/// How a destination is written.
#[derive(Debug)]
enum Sink {
    /// Through a temporary file beside `target`, then renamed to it.
    Replace { target: PathBuf, tmp: NamedTempFile },
    /// Opened (not created, not truncated) and written through.
    Direct(PathBuf),
    /// The process's stdout.
    Stdout,
}

/// One destination, checked, with what its messages call it.
#[derive(Debug)]
pub struct Output {
    /// `-o x.json`, `--trials-out t.csv`, `stdout`.
    what: String,
    sink: Sink,
    identity: Identity,
    char_device: bool,
}

/// A destination as a command names it: the flag and the path (`-` for stdout).
pub struct Dest<'a> {
    pub flag: &'static str,
    pub path: &'a Path,
}

impl<'a> Dest<'a> {
    pub fn new(flag: &'static str, path: &'a Path) -> Dest<'a> {
        Dest { flag, path }
    }

    /// The command's stdout.
    pub fn stdout() -> Dest<'static> {
        Dest {
            flag: "",
            path: Path::new("-"),
        }
    }

    fn what(&self) -> String {
        if self.flag.is_empty() {
            "stdout".into()
        } else {
            format!("{} {}", self.flag, self.path.display())
        }
    }
}

/// `path` or, when absent, stdout.
pub fn or_stdout<'a>(flag: &'static str, path: Option<&'a Path>) -> Dest<'a> {
    match path {
        Some(p) => Dest::new(flag, p),
        None => Dest::stdout(),
    }
}

fn refuse(what: &str, why: impl std::fmt::Display) -> Failure {
    Failure::Usage(format!("{what}: {why}"))
}

fn identity_of(meta: &std::fs::Metadata) -> Identity {
    Identity::Inode(meta.dev(), meta.ino())
}

fn is_char_device(meta: &std::fs::Metadata) -> bool {
    meta.file_type().is_char_device()
}

/// The path that a chain of symbolic links starting at `path` ends at (which does not exist: a
/// dangling link), at most 40 links deep as the kernel allows.
fn dangling_target(path: &Path, what: &str) -> Result<PathBuf, Failure> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&p).map_err(|e| refuse(what, e))?;
                let dir = p.parent().unwrap_or(Path::new("."));
                p = dir.join(link);
            }
            _ => return Ok(p),
        }
    }
    Err(refuse(what, "too many levels of symbolic links"))
}

/// The file name of `path`, checked: a name, not a folder's, and not too long.
fn file_name<'p>(path: &'p Path, what: &str) -> Result<&'p std::ffi::OsStr, Failure> {
    if path.as_os_str().is_empty() {
        return Err(refuse(what, "an empty path"));
    }
    let ends_in_slash = path.as_os_str().as_bytes().last() == Some(&b'/');
    let name = path
        .file_name()
        .filter(|_| !ends_in_slash)
        .ok_or_else(|| refuse(what, "names a folder, not a file"))?;
    if name.len() > NAME_MAX {
        return Err(refuse(
            what,
            format!(
                "file name too long ({} bytes, at most {NAME_MAX})",
                name.len()
            ),
        ));
    }
    Ok(name)
}

/// A path that does not exist: its parent folder must exist and be writable.
fn new_file(path: &Path, what: &str) -> Result<(PathBuf, Identity), Failure> {
    let name = file_name(path, what)?;
    let parent = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let dir = match std::fs::canonicalize(parent) {
        Ok(d) if d.is_dir() => d,
        Ok(_) => {
            return Err(refuse(
                what,
                format!("{} is not a folder", parent.display()),
            ))
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            return Err(refuse(
                what,
                format!("folder {} does not exist", parent.display()),
            ))
        }
        Err(e) => return Err(refuse(what, format!("{}: {e}", parent.display()))),
    };
    let target = dir.join(name);
    Ok((target.clone(), Identity::Name(target)))
}

/// A temporary file beside `target`, made now so that a folder that cannot be written in is
/// refused before the work.
fn temp_beside(target: &Path, what: &str) -> Result<NamedTempFile, Failure> {
    losloc::report::io::temp_beside(target).map_err(|e| {
        let dir = target.parent().unwrap_or(Path::new("."));
        refuse(what, format!("cannot write in {}: {e}", dir.display()))
    })
}

/// Whether the real user may write `path` (an existing FIFO or device).
fn writable(path: &Path) -> io::Result<()> {
    let c = std::ffi::CString::new(path.as_os_str().as_bytes())
        .map_err(|e| io::Error::new(io::ErrorKind::InvalidInput, e))?;
    // SAFETY: a NUL-terminated string that outlives the call.
    if unsafe { libc::access(c.as_ptr(), libc::W_OK) } == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Resolves and checks one destination.
fn resolve(d: &Dest) -> Result<Output, Failure> {
    let what = d.what();
    if d.path == Path::new("-") {
        if stdio::stdout_closed() {
            return Err(refuse(
                &what,
                "closed: the output has nowhere to go (give -o FILE)",
            ));
        }
        // SAFETY: fstat of descriptor 1 into a zeroed struct we own.
        let mut st: libc::stat = unsafe { std::mem::zeroed() };
        let ok = unsafe { libc::fstat(1, &mut st) } == 0;
        return Ok(Output {
            what,
            sink: Sink::Stdout,
            identity: if ok {
                Identity::Inode(st.st_dev, st.st_ino)
            } else {
                Identity::Name(PathBuf::from("-"))
            },
            char_device: ok && (st.st_mode & libc::S_IFMT) == libc::S_IFCHR,
        });
    }
    let exists = std::fs::symlink_metadata(d.path).is_ok();
    let followed = std::fs::metadata(d.path);
    let (sink, identity, char_device) = match followed {
        Ok(m) if m.is_dir() => return Err(refuse(&what, "is a directory")),
        Ok(m) if m.is_file() => {
            file_name(d.path, &what)?;
            let target = std::fs::canonicalize(d.path).map_err(|e| refuse(&what, e))?;
            let tmp = temp_beside(&target, &what)?;
            (Sink::Replace { target, tmp }, identity_of(&m), false)
        }
        Ok(m) => {
            writable(d.path).map_err(|e| refuse(&what, format!("cannot write: {e}")))?;
            (
                Sink::Direct(d.path.to_path_buf()),
                identity_of(&m),
                is_char_device(&m),
            )
        }
        Err(_) => {
            // A new file, or a dangling link whose target will be created.
            let path = if exists {
                dangling_target(d.path, &what)?
            } else {
                d.path.to_path_buf()
            };
            file_name(d.path, &what)?;
            let (target, identity) = new_file(&path, &what)?;
            let tmp = temp_beside(&target, &what)?;
            (Sink::Replace { target, tmp }, identity, false)
        }
    };
    Ok(Output {
        what,
        sink,
        identity,
        char_device,
    })
}

/// Resolves and checks every destination against the inputs (`(what, path)`, e.g.
/// `("the experiment", p)`) and each other, before any work: see the module's text.
pub fn prepare(dests: &[Dest], inputs: &[(&str, &Path)]) -> Result<Vec<Output>, Failure> {
    let outputs = dests.iter().map(resolve).collect::<Result<Vec<_>, _>>()?;
    for o in outputs.iter().filter(|o| !o.char_device) {
        for (role, input) in inputs {
            let same = std::fs::metadata(input).is_ok_and(|m| identity_of(&m) == o.identity);
            if same {
                return Err(refuse(
                    &o.what,
                    format!(
                        "is also the input {} ({role}): writing it would destroy it",
                        input.display()
                    ),
                ));
            }
        }
    }
    for (i, a) in outputs.iter().enumerate() {
        for b in outputs[i + 1..].iter().filter(|b| b.identity == a.identity) {
            if !(a.char_device && b.char_device) {
                return Err(Failure::Usage(format!(
                    "{} and {}: the same file: each output needs its own",
                    a.what, b.what
                )));
            }
        }
    }
    Ok(outputs)
}

/// [`prepare`] of one destination.
pub fn prepare_one(dest: Dest, inputs: &[(&str, &Path)]) -> Result<Output, Failure> {
    let mut v = prepare(&[dest], inputs)?;
    Ok(v.remove(0))
}

/// An output open for streaming (see [`Output::stream`]).
pub enum Stream<'a> {
    File(&'a File),
    Owned(File),
    Stdout(io::StdoutLock<'static>),
}

impl Write for Stream<'_> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            Stream::File(f) => f.write(buf),
            Stream::Owned(f) => f.write(buf),
            Stream::Stdout(s) => s.write(buf),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        match self {
            Stream::File(f) => f.flush(),
            Stream::Owned(f) => f.flush(),
            Stream::Stdout(s) => s.flush(),
        }
    }
}

impl Output {
    /// What messages call it: `-o x.json`, `stdout`.
    pub fn what(&self) -> &str {
        &self.what
    }

    /// The temporary file, for removal on a signal.
    pub fn temp_path(&self) -> Option<PathBuf> {
        match &self.sink {
            Sink::Replace { tmp, .. } => Some(tmp.path().to_path_buf()),
            _ => None,
        }
    }

    fn failed(&self, e: &io::Error) -> Failure {
        write_failure(&self.what, e)
    }

    /// Where to stream the output: its temporary file, the opened FIFO or device, or stdout.
    /// [`Output::commit`] then puts it in place.
    pub fn stream(&self) -> Result<Stream<'_>, Failure> {
        match &self.sink {
            Sink::Replace { tmp, .. } => Ok(Stream::File(tmp.as_file())),
            Sink::Direct(p) => OpenOptions::new()
                .write(true)
                .open(p)
                .map(Stream::Owned)
                .map_err(|e| self.failed(&e)),
            Sink::Stdout => Ok(Stream::Stdout(io::stdout().lock())),
        }
    }

    /// Puts a streamed output in place: renames the temporary file to its target.
    pub fn commit(self) -> Result<(), Failure> {
        match self.sink {
            Sink::Replace { target, tmp } => losloc::report::io::persist(tmp, &target)
                .map_err(|e| Failure::Runtime(format!("{}: cannot write: {e}", self.what))),
            Sink::Direct(_) | Sink::Stdout => Ok(()),
        }
    }

    /// Writes the whole of `bytes` and puts it in place.
    pub fn write_all(self, bytes: &[u8]) -> Result<(), Failure> {
        if let Sink::Stdout = self.sink {
            return stdio::to_stdout(bytes);
        }
        {
            let mut s = self.stream()?;
            s.write_all(bytes)
                .and_then(|()| s.flush())
                .map_err(|e| self.failed(&e))?;
        }
        self.commit()
    }
}

/// Several files into one folder (`reproduce --out DIR`): every file written to a temporary file
/// beside its final name first, then renamed file by file; the folder itself is never replaced.
pub fn write_folder(
    flag: &str,
    dir: &Path,
    files: &[(PathBuf, &[u8])],
) -> Result<Vec<PathBuf>, Failure> {
    let what = format!("{flag} {}", dir.display());
    // A name taken by a folder would fail its rename after others were renamed: refuse first.
    if let Some((rel, _)) = files.iter().find(|(rel, _)| dir.join(rel).is_dir()) {
        return Err(refuse(
            &what,
            format!("{} is a directory", dir.join(rel).display()),
        ));
    }
    let mut staged = Vec::with_capacity(files.len());
    for (rel, bytes) in files {
        let target = dir.join(rel);
        let folder = target.parent().unwrap_or(dir);
        std::fs::create_dir_all(folder)
            .map_err(|e| refuse(&what, format!("cannot make {}: {e}", folder.display())))?;
        let mut tmp = temp_beside(&target, &what)?;
        tmp.write_all(bytes)
            .map_err(|e| Failure::Runtime(format!("{}: cannot write: {e}", target.display())))?;
        staged.push((tmp, target));
    }
    let mut written = Vec::with_capacity(staged.len());
    for (tmp, target) in staged {
        losloc::report::io::persist(tmp, &target)
            .map_err(|e| Failure::Runtime(format!("{}: cannot write: {e}", target.display())))?;
        written.push(target);
    }
    Ok(written)
}

/// `reproduce --out DIR`, checked before the work: DIR is a folder that can be written in, or does
/// not exist and its parent is one (it is made then); `file` in it is not a folder and `folder`
/// in it is not a file.
pub fn check_folder(flag: &str, dir: &Path, file: &str, folder: &str) -> Result<(), Failure> {
    let what = format!("{flag} {}", dir.display());
    if dir.join(file).is_dir() {
        return Err(refuse(
            &what,
            format!("{} is a directory", dir.join(file).display()),
        ));
    }
    if dir.join(folder).exists() && !dir.join(folder).is_dir() {
        return Err(refuse(
            &what,
            format!("{} is not a folder", dir.join(folder).display()),
        ));
    }
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => {
            let probe = temp_beside(&dir.join("probe"), &what)?;
            drop(probe);
            Ok(())
        }
        Ok(_) => Err(refuse(&what, "is not a folder")),
        Err(_) => {
            let (target, _) = new_file(dir, &what)?;
            let probe = temp_beside(&target, &what)?;
            drop(probe);
            Ok(())
        }
    }
}
