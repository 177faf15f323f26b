//! Slurm job arrays for sharded studies: the text of the array and merge batch scripts, built
//! from a typed [`ScriptSpec`], and which shards of a submitted study still need running.
//!
//! Every value that goes into a script is checked and escaped for the parser that reads it:
//!
//! * no value may hold a control character (newline, carriage return, NUL, tab, escape, …):
//!   a newline would end a `#SBATCH` line or a shell command and start another one;
//! * in the shell part, each word is POSIX single-quoted unless it consists only of characters
//!   that are literal in every shell (`[A-Za-z0-9_-./=:,+@%]`); a `'` inside is written `'\''`.
//!   Nothing is ever expanded: `$(…)`, backticks, `;`, spaces and globs stay plain text;
//! * in `#SBATCH` lines, which sbatch reads with its own rules (a `"` or a `'` opens a quoted
//!   section closed by the same character, `\` escapes the next character, an unescaped `#`
//!   starts a comment, whitespace separates arguments; `_get_argument` in Slurm's
//!   `src/sbatch/opt.c`), each of `\ " ' #`, space and tab is escaped with a backslash, and a
//!   `%` in a path given to `--output` is doubled (Slurm's file-name patterns);
//! * comments quote the values they show, shell-style.

use super::StudyError;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What a pair of scripts (the array and its merge job) runs.
#[derive(Debug, Clone)]
pub struct ScriptSpec {
    /// `sweep` or `sensitivity`.
    pub kind: String,
    /// The study's command-line words after `rocs`, without its output directory.
    pub study_words: Vec<String>,
    /// Number of runs of the whole study.
    pub n_jobs: usize,
    /// Absolute path of the rocs binary the tasks run.
    pub rocs_exe: PathBuf,
    /// Working directory of the tasks (relative paths of the study words are relative to it).
    pub workdir: PathBuf,
    /// The study's output directory (absolute): shard K goes to `out/shard-K`.
    pub out: PathBuf,
    /// Number of shards (array size).
    pub shards: usize,
    /// The shards to run (all, or those to resubmit), ascending.
    pub indices: Vec<usize>,
    /// Job name of the array; the merge job is `<name>-merge`.
    pub job_name: String,
    /// CPUs per task; each task runs that many threads.
    pub cpus_per_task: usize,
    /// Memory per task (sbatch `--mem`).
    pub mem: String,
    /// Time limit of each task and of the merge job (sbatch `--time`).
    pub time: String,
    /// Partition, if not the cluster's default.
    pub partition: Option<String>,
    /// Account to charge.
    pub account: Option<String>,
    /// At most this many tasks at once (the array's `%M`).
    pub max_running: Option<usize>,
    /// Further sbatch options for both jobs, each one argument such as `--qos=long`.
    pub sbatch_options: Vec<String>,
}

/// The two scripts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Scripts {
    /// The job array: task K runs shard K.
    pub array: String,
    /// The merge job, to submit with `--dependency=afterok:<array job id>`.
    pub merge: String,
}

/// Quotes a word for a POSIX shell: unchanged when every character is literal in every shell,
/// otherwise in single quotes with each `'` written `'\''`.
pub fn shell_quote(word: &str) -> String {
    let safe = !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-./=:,+@%".contains(c));
    if safe {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

/// [`shell_quote`] of a path.
pub fn shell_quote_path(path: &Path) -> String {
    shell_quote(&path.display().to_string())
}

/// Escapes one argument of a `#SBATCH` line for sbatch's parser (see the module documentation).
fn sbatch_escape(value: &str) -> String {
    let mut out = String::with_capacity(value.len());
    for c in value.chars() {
        if matches!(c, '\\' | '"' | '\'' | '#' | ' ' | '\t') {
            out.push('\\');
        }
        out.push(c);
    }
    out
}

/// Refuses a value holding a control character, naming the setting and showing the value
/// with the character escaped.
fn plain(setting: &str, value: &str) -> Result<(), StudyError> {
    match value.chars().find(|c| c.is_control()) {
        None => Ok(()),
        Some(c) => Err(StudyError::Setting {
            setting: setting.into(),
            value: format!("{value:?}"),
            allowed: format!(
                "text without control characters (found {c:?}): it is written into a batch script"
            ),
        }),
    }
}

/// Shard indices as an array specification: `0-7` for all `count`, or `1,3,5` for a subset.
pub fn array_spec(indices: &[usize], count: usize) -> String {
    if indices.len() == count && count > 0 {
        format!("0-{}", count - 1)
    } else {
        indices
            .iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join(",")
    }
}

impl ScriptSpec {
    /// Checks every value that goes into the scripts.
    fn check(&self) -> Result<(), StudyError> {
        let setting = |s: &str, v: String, a: &str| StudyError::Setting {
            setting: s.into(),
            value: v,
            allowed: a.into(),
        };
        if self.shards == 0 {
            return Err(setting("shards", "0".into(), "at least 1"));
        }
        if self.cpus_per_task == 0 {
            return Err(setting("CPUs per task", "0".into(), "at least 1"));
        }
        if self.max_running == Some(0) {
            return Err(setting("maximum running tasks", "0".into(), "at least 1"));
        }
        if let Some(&k) = self.indices.iter().find(|&&k| k >= self.shards) {
            return Err(setting(
                "shard index",
                k.to_string(),
                &format!("below the number of shards {}", self.shards),
            ));
        }
        for w in &self.study_words {
            plain("study argument", w)?;
        }
        plain("kind", &self.kind)?;
        plain("rocs binary path", &self.rocs_exe.display().to_string())?;
        plain("working directory", &self.workdir.display().to_string())?;
        plain("output directory", &self.out.display().to_string())?;
        plain("job name", &self.job_name)?;
        if self.job_name.is_empty() {
            return Err(setting("job name", "\"\"".into(), "a non-empty name"));
        }
        plain("memory", &self.mem)?;
        plain("time limit", &self.time)?;
        for (name, v) in [("partition", &self.partition), ("account", &self.account)] {
            if let Some(v) = v {
                plain(name, v)?;
            }
        }
        for o in &self.sbatch_options {
            plain("sbatch option", o)?;
            if !o.starts_with('-') {
                return Err(setting(
                    "sbatch option",
                    format!("{o:?}"),
                    "an option such as --qos=long (starting with -)",
                ));
            }
        }
        Ok(())
    }

    fn header(&self, name: &str, log: &str) -> String {
        let mut s = String::new();
        let mut line = |option: &str, value: &str| {
            let _ = writeln!(s, "#SBATCH {option}={}", sbatch_escape(value));
        };
        line("--job-name", name);
        line("--cpus-per-task", &self.cpus_per_task.to_string());
        line("--ntasks", "1");
        line("--mem", &self.mem);
        line("--time", &self.time);
        if let Some(p) = &self.partition {
            line("--partition", p);
        }
        if let Some(a) = &self.account {
            line("--account", a);
        }
        line("--chdir", &self.workdir.display().to_string());
        line("--output", log);
        line("--open-mode", "append");
        for o in &self.sbatch_options {
            let _ = writeln!(s, "#SBATCH {}", sbatch_escape(o));
        }
        s
    }

    /// The log file pattern for sbatch `--output`: `out/slurm-logs/<pattern>`, with a `%` of
    /// the user's directory doubled so that Slurm does not read it as a pattern.
    fn log_pattern(&self, pattern: &str) -> String {
        let dir = self.out.join("slurm-logs").display().to_string();
        format!("{}/{pattern}", dir.replace('%', "%%"))
    }

    /// The array and merge scripts, or the first value that cannot be written into them.
    pub fn scripts(&self) -> Result<Scripts, StudyError> {
        self.check()?;
        let n = self.shards;
        let c = self.cpus_per_task;
        let study = self
            .study_words
            .iter()
            .map(|w| shell_quote(w))
            .collect::<Vec<_>>()
            .join(" ");
        let out = shell_quote_path(&self.out);
        let rocs = shell_quote_path(&self.rocs_exe);
        let version = env!("CARGO_PKG_VERSION");
        let mut array_line = array_spec(&self.indices, n);
        if let Some(m) = self.max_running {
            let _ = write!(array_line, "%{m}");
        }

        let mut a = String::from("#!/bin/bash\n");
        let _ = writeln!(
            a,
            "# Written by rocs {version} (`rocs slurm`): {kind} study of {jobs} runs in {n} shards.\n\
# Task K runs shard K/{n} into {out}/shard-K with --resume: a requeued or resubmitted task\n\
# continues its journal without recomputing. The -merge.sh script next to this one joins them.",
            kind = self.kind,
            jobs = self.n_jobs,
        );
        let _ = writeln!(a, "#SBATCH --array={array_line}");
        a.push_str(&self.header(&self.job_name, &self.log_pattern("%x-%A_%a.out")));
        let _ = writeln!(a, "#SBATCH --requeue");
        let _ = write!(
            a,
            "set -euo pipefail\n\
ROCS={rocs}\n\
OUT={out}\n\
K=${{SLURM_ARRAY_TASK_ID:?submit this script with sbatch: it is a job array}}\n\
echo \"rocs shard $K/{n} on ${{SLURMD_NODENAME:-$(hostname)}}, ${{SLURM_CPUS_PER_TASK:-{c}}} threads, job ${{SLURM_ARRAY_JOB_ID:-?}}_$K\"\n\
exec \"$ROCS\" {study} --shard \"$K/{n}\" --resume --threads \"${{SLURM_CPUS_PER_TASK:-{c}}}\" --out \"$OUT/shard-$K\"\n",
        );

        let mut m = String::from("#!/bin/bash\n");
        let _ = writeln!(
            m,
            "# Written by rocs {version} (`rocs slurm`): joins the {n} shards of {out} once the array\n\
# succeeded (submit with --dependency=afterok:<array job id>)."
        );
        m.push_str(&self.header(
            &format!("{}-merge", self.job_name),
            &self.log_pattern("%x-%j.out"),
        ));
        let _ = write!(
            m,
            "set -euo pipefail\n\
ROCS={rocs}\n\
OUT={out}\n\
exec \"$ROCS\" merge --out \"$OUT\" \"$OUT\"/shard-*\n",
        );
        Ok(Scripts { array: a, merge: m })
    }
}

/// Writes a script atomically, executable (the mode is set before the rename).
pub fn write_script(path: &Path, text: &str) -> Result<(), StudyError> {
    crate::fsio::write_atomic_with(path, |tmp| {
        std::fs::write(tmp, text)?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(tmp, std::fs::Permissions::from_mode(0o755))?;
        }
        Ok(())
    })
    .map_err(|e| StudyError::Io {
        path: path.display().to_string(),
        source: e.into_io(),
    })
}

/// The scripts of a [`ScriptSpec`] as written by [`ScriptSpec::write`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WrittenScripts {
    /// The job array script; `None` when no shard is to run (only the merge is needed).
    pub array: Option<PathBuf>,
    /// The merge job script, beside the array script: `<stem>-merge.sh`.
    pub merge: PathBuf,
    /// The shell commands that submit them in order (the merge after the array succeeds).
    pub submit_commands: String,
}

impl ScriptSpec {
    /// Writes the array script to `array_path` (unless no shard is to run) and the merge script
    /// beside it, and creates the `slurm-logs` folder of the study's output directory.
    pub fn write(&self, array_path: &Path) -> Result<WrittenScripts, StudyError> {
        let scripts = self.scripts()?;
        let stem = array_path
            .file_stem()
            .map_or("rocs-slurm".into(), |s| s.to_string_lossy().into_owned());
        let merge = array_path.with_file_name(format!("{stem}-merge.sh"));
        let logs = self.out.join("slurm-logs");
        crate::fsio::create_dir_durable(&logs).map_err(|e| StudyError::Io {
            path: logs.display().to_string(),
            source: e,
        })?;
        let array = (!self.indices.is_empty()).then(|| array_path.to_path_buf());
        if let Some(a) = &array {
            write_script(a, &scripts.array)?;
        }
        write_script(&merge, &scripts.merge)?;
        let submit_commands = match &array {
            None => format!("  sbatch {}", shell_quote_path(&merge)),
            Some(a) => format!(
                "  jobid=$(sbatch --parsable {} | cut -d';' -f1)\n  sbatch --dependency=afterok:$jobid {}",
                shell_quote_path(a),
                shell_quote_path(&merge)
            ),
        };
        Ok(WrittenScripts {
            array,
            merge,
            submit_commands,
        })
    }
}

/// A shard that needs (re)running, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FailedShard {
    /// Its index.
    pub index: usize,
    /// Why, in words (`no journal (…)`, `2 of 8 runs in …`).
    pub reason: String,
}

/// The shards of the study `fingerprint` in `out` (shard K's journal in `out/shard-K`) whose
/// journal is missing or incomplete (see [`super::shards::status`]).
pub fn failed_shards(
    out: &Path,
    count: usize,
    fingerprint: &str,
) -> Result<Vec<FailedShard>, StudyError> {
    Ok(super::shards::status(out, count, fingerprint)?
        .into_iter()
        .enumerate()
        .filter_map(|(index, s)| s.reason().map(|reason| FailedShard { index, reason }))
        .collect())
}

/// Failures of submitting a script with sbatch.
#[derive(Debug, thiserror::Error)]
pub enum SubmitError {
    /// No `sbatch` on the PATH.
    #[error(
        "sbatch not found on the PATH (is this a Slurm login node?); the job script is written: \
{script}\nsubmit it where Slurm is installed with:\n{commands}"
    )]
    NoSbatch {
        /// The script that was to be submitted.
        script: String,
        /// The commands to submit by hand.
        commands: String,
    },
    /// sbatch could not be started.
    #[error("cannot run `{command}`: {source}")]
    Spawn {
        /// The command line.
        command: String,
        /// The cause.
        source: std::io::Error,
    },
    /// sbatch refused the job or printed no job id.
    #[error("`{command}` failed ({status}): {message}")]
    Sbatch {
        /// The command line.
        command: String,
        /// Its exit status.
        status: String,
        /// What it printed.
        message: String,
    },
}

impl SubmitError {
    /// Whether the user must change something (no sbatch here: exit status 2) rather than a
    /// failure of the cluster (1).
    pub fn is_input_error(&self) -> bool {
        matches!(self, SubmitError::NoSbatch { .. })
    }
}

/// Runs `sbatch --parsable EXTRA SCRIPT` (no shell in between) and returns the job id.
/// `commands` is what the user can run by hand, shown when sbatch is missing.
pub fn submit(extra: &[String], script: &Path, commands: &str) -> Result<String, SubmitError> {
    let line = format!(
        "sbatch --parsable {}{}",
        extra
            .iter()
            .map(|e| format!("{} ", shell_quote(e)))
            .collect::<String>(),
        shell_quote_path(script)
    );
    let output = match std::process::Command::new("sbatch")
        .arg("--parsable")
        .args(extra)
        .arg(script)
        .output()
    {
        Ok(o) => o,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(SubmitError::NoSbatch {
                script: script.display().to_string(),
                commands: commands.to_string(),
            })
        }
        Err(source) => {
            return Err(SubmitError::Spawn {
                command: line,
                source,
            })
        }
    };
    let stdout = String::from_utf8_lossy(&output.stdout);
    // `--parsable` prints `<id>` or `<id>;<cluster>`.
    let id = stdout.trim().split(';').next().unwrap_or("").trim();
    if !output.status.success() || id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(SubmitError::Sbatch {
            command: line,
            status: output.status.to_string(),
            message: format!(
                "{}{}",
                String::from_utf8_lossy(&output.stderr).trim(),
                stdout
            ),
        });
    }
    Ok(id.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> ScriptSpec {
        ScriptSpec {
            kind: "sweep".into(),
            study_words: vec!["sweep".into(), "--steps".into(), "3".into()],
            n_jobs: 9,
            rocs_exe: "/opt/rocs/bin/rocs".into(),
            workdir: "/home/u".into(),
            out: "/scratch/u/out".into(),
            shards: 3,
            indices: vec![0, 1, 2],
            job_name: "rocs-sweep".into(),
            cpus_per_task: 2,
            mem: "2G".into(),
            time: "01:00:00".into(),
            partition: None,
            account: None,
            max_running: None,
            sbatch_options: vec![],
        }
    }

    #[test]
    fn shell_quoting_is_posix_single_quotes() {
        assert_eq!(shell_quote("space.toml"), "space.toml");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
        assert_eq!(shell_quote("$(x)`y`"), "'$(x)`y`'");
        assert_eq!(shell_quote(""), "''");
        assert_eq!(shell_quote("~"), "'~'");
    }

    #[test]
    fn sbatch_lines_escape_what_sbatch_would_interpret() {
        assert_eq!(sbatch_escape("my job #1 \"x\""), r#"my\ job\ \#1\ \"x\""#);
        assert_eq!(sbatch_escape("plain"), "plain");
        // sbatch's parser (src/sbatch/opt.c, _get_argument) opens a quoted section at `'`
        // as at `"`: an unmatched one is fatal, a pair is dropped.
        assert_eq!(sbatch_escape("o'dir"), r"o\'dir");
    }

    #[test]
    fn r10_7_control_characters_are_refused_in_every_value() {
        let hostile = ["a\nb", "a\rb", "a\0b", "a\tb", "a\u{1b}b", "a\u{85}b"];
        type Set = fn(&mut ScriptSpec, String);
        let setters: [(&str, Set); 8] = [
            ("output directory", |s, v| s.out = PathBuf::from(v)),
            ("job name", |s, v| s.job_name = v),
            ("sbatch option", |s, v| {
                s.sbatch_options = vec![format!("--{v}")]
            }),
            ("study argument", |s, v| s.study_words.push(v)),
            ("memory", |s, v| s.mem = v),
            ("time limit", |s, v| s.time = v),
            ("partition", |s, v| s.partition = Some(v)),
            ("account", |s, v| s.account = Some(v)),
        ];
        for (name, set) in setters {
            for h in hostile {
                let mut s = spec();
                set(&mut s, h.to_string());
                let err = s.scripts().unwrap_err().to_string();
                assert!(
                    err.contains(name) && err.contains("control characters"),
                    "{name} {h:?}: {err}"
                );
            }
        }
        let mut s = spec();
        s.sbatch_options = vec!["qos=long".into()];
        assert!(s
            .scripts()
            .unwrap_err()
            .to_string()
            .contains("starting with -"));
    }

    #[test]
    fn comments_show_values_quoted() {
        let mut s = spec();
        s.out = "/scratch/my out".into();
        let scripts = s.scripts().unwrap();
        for text in [&scripts.array, &scripts.merge] {
            for line in text.lines().filter(|l| l.starts_with("# ")) {
                assert!(
                    !line.contains("/scratch/my out") || line.contains("'/scratch/my out'"),
                    "{line}"
                );
            }
        }
        assert!(scripts
            .array
            .contains("#SBATCH --output=/scratch/my\\ out/slurm-logs/"));
    }
}
