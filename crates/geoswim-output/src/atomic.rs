//! Atomic file output: write to a temporary file in the target's directory, then rename it
//! into place, so that readers never see a half-written output file.
//!
//! Error messages name the target path on their last line
//! (`"cannot write file: <cause>\nFile path: <path>"`).

use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Result, anyhow};

/// Distinguishes temporary files of concurrent writes within one process.
static TEMP_COUNTER: AtomicUsize = AtomicUsize::new(0);

/// Writes `bytes` to `path` atomically.
///
/// The data go to a temporary file in the same directory (named
/// `.<stem>.tmp-<pid>-<n>.<ext>`), which is flushed to disk and then renamed over `path`.
/// On failure the temporary file is removed and `path` is left as it was. A missing parent
/// directory is created (see [`create_parent`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |tmp| {
        let mut file = OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .open(tmp)
            .map_err(|e| anyhow!("cannot create temporary file {}: {e}", tmp.display()))?;
        file.write_all(bytes)
            .map_err(|e| anyhow!("cannot write temporary file {}: {e}", tmp.display()))?;
        // `write_atomic_with` flushes the file to disk before renaming it.
        Ok(())
    })
}

/// Lets `write` produce the output at a temporary path, then renames it atomically to `path`.
///
/// This is for libraries that insist on writing files themselves (e.g. plotters' bitmap
/// backend). The temporary path is in the same directory as `path` and keeps its extension
/// (`.<stem>.tmp-<pid>-<n>.<ext>`), since some writers pick the file format from it. `write`
/// must create the file at the given path; if it fails, or creates nothing, the temporary file
/// is removed and `path` is left as it was. Errors of `write` are reported with their whole
/// cause chain, followed by the target path on the last line.
pub fn write_atomic_with(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let fail = |cause: &dyn std::fmt::Display| {
        anyhow!("cannot write file: {cause}\nFile path: {}", path.display())
    };
    create_parent(path).map_err(|e| fail(&format_args!("{e:#}")))?;
    let tmp = temp_path(path).map_err(|e| fail(&e))?;
    let result = write(&tmp).and_then(|()| {
        if !tmp.is_file() {
            return Err(anyhow!("the writer created no file at {}", tmp.display()));
        }
        // Make the contents durable before the rename publishes them.
        File::open(&tmp)
            .and_then(|file| file.sync_all())
            .map_err(|e| anyhow!("cannot flush {} to disk: {e}", tmp.display()))?;
        fs::rename(&tmp, path)
            .map_err(|e| anyhow!("cannot rename {} into place: {e}", tmp.display()))
    });
    match result {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(fail(&format_args!("{e:#}")))
        }
    }
}

/// Refuses an output path whose extension names another format than MCAP (`o.csv`,
/// `o.c3d`, `o.json`): geoswim logs are MCAP, and a `.csv` file holding MCAP bytes
/// fools every tool that trusts the name. No extension, or `.mcap` in any case, passes.
pub fn require_mcap_output(path: &Path, flag: &str) -> Result<()> {
    match path.extension().and_then(|e| e.to_str()) {
        Some(ext) if !ext.eq_ignore_ascii_case("mcap") => anyhow::bail!(
            "{flag} {}: geoswim writes its logs as MCAP, not .{ext}; name the output \
             {}.mcap",
            path.display(),
            path.with_extension("").display()
        ),
        _ => Ok(()),
    }
}

/// Creates the directory that will hold the output file `path`, with its parents, if it does
/// not exist yet (`--out results/run1.mcap` in a fresh folder). Nothing is created for a bare
/// file name.
pub fn create_parent(path: &Path) -> Result<()> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() && !dir.is_dir() => fs::create_dir_all(dir)
            .map_err(|e| anyhow!("cannot create the output directory {}: {e}", dir.display())),
        _ => Ok(()),
    }
}

/// The temporary path used for writing `path`: same directory, same extension, hidden name.
fn temp_path(path: &Path) -> Result<PathBuf> {
    let file_name = path
        .file_name()
        .ok_or_else(|| anyhow!("the path does not name a file"))?;
    let stem = path
        .file_stem()
        .unwrap_or(file_name)
        .to_string_lossy()
        .into_owned();
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut name = format!(".{stem}.tmp-{}-{n}", std::process::id());
    if let Some(ext) = path.extension() {
        name.push('.');
        name.push_str(&ext.to_string_lossy());
    }
    Ok(path.with_file_name(name))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // a failing unwrap is a failing test
mod tests {
    use super::*;

    #[test]
    fn missing_parent_directories_are_created() {
        let dir = scratch_dir("parent");
        let target = dir.join("a").join("b").join("out.txt");
        write_atomic(&target, b"x").unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"x");
        // a parent that is a file cannot be created: an error naming the target, nothing written
        let blocked = dir.join("out.txt-as-dir");
        fs::write(&blocked, b"file").unwrap();
        let err = write_atomic(&blocked.join("x.txt"), b"y").unwrap_err();
        assert!(format!("{err:#}").contains("x.txt"), "{err:#}");
        assert_eq!(fs::read(&blocked).unwrap(), b"file");
        fs::remove_dir_all(&dir).unwrap();
    }

    fn scratch_dir(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "geoswim-atomic-{tag}-{}-{}",
            std::process::id(),
            TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn writes_and_replaces_without_leftovers() {
        let dir = scratch_dir("replace");
        let target = dir.join("out.json");
        write_atomic(&target, b"first").unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"first");
        write_atomic(&target, b"second, longer").unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"second, longer");
        assert_eq!(entries(&dir), vec!["out.json".to_string()]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn temp_path_keeps_extension_and_directory() {
        let tmp = temp_path(Path::new("/some/dir/figure.png")).unwrap();
        assert_eq!(tmp.parent(), Some(Path::new("/some/dir")));
        assert_eq!(tmp.extension().unwrap(), "png");
        let name = tmp.file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.starts_with(".figure.tmp-"), "{name}");
        let bare = temp_path(Path::new("noext")).unwrap();
        let bare = bare.file_name().unwrap().to_string_lossy().into_owned();
        assert!(bare.starts_with(".noext.tmp-"), "{bare}");
        assert!(temp_path(Path::new("/")).is_err());
    }

    #[test]
    fn with_callback_sees_same_extension_and_renames() {
        let dir = scratch_dir("with");
        let target = dir.join("plot.svg");
        write_atomic_with(&target, |tmp| {
            assert_eq!(tmp.extension().unwrap(), "svg");
            assert_eq!(tmp.parent(), Some(dir.as_path()));
            fs::write(tmp, "<svg/>")?;
            Ok(())
        })
        .unwrap();
        assert_eq!(fs::read_to_string(&target).unwrap(), "<svg/>");
        assert_eq!(entries(&dir), vec!["plot.svg".to_string()]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failing_callback_leaves_target_untouched_and_cleans_up() {
        let dir = scratch_dir("fail");
        let target = dir.join("keep.txt");
        fs::write(&target, "old").unwrap();
        let err = write_atomic_with(&target, |tmp| {
            fs::write(tmp, "partial")?;
            Err(anyhow!("renderer exploded"))
        })
        .unwrap_err();
        let msg = format!("{err:#}");
        assert!(msg.contains("renderer exploded"), "{msg}");
        assert!(
            msg.ends_with(&format!("File path: {}", target.display())),
            "{msg}"
        );
        assert_eq!(fs::read_to_string(&target).unwrap(), "old");
        assert_eq!(entries(&dir), vec!["keep.txt".to_string()]);

        let err = write_atomic_with(&target, |_| Ok(())).unwrap_err();
        assert!(format!("{err:#}").contains("created no file"));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn uncreatable_directory_names_the_path_last() {
        // the parent "directory" is a file, so it can be neither used nor created
        let dir = scratch_dir("blocked");
        let blocker = dir.join("not-a-dir");
        fs::write(&blocker, b"").unwrap();
        let target = blocker.join("x.npz");
        let err = write_atomic(&target, b"data").unwrap_err();
        let msg = format!("{err:#}");
        assert!(msg.starts_with("cannot write file"), "{msg}");
        assert!(
            msg.ends_with(&format!("\nFile path: {}", target.display())),
            "{msg}"
        );
        fs::remove_dir_all(&dir).unwrap();
    }
}
