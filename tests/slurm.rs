//! `rocs slurm` without a cluster: the scripts it writes, submission through a stand-in sbatch,
//! the error without sbatch, and the detection of failed shards on real and damaged journals.

mod util;

use rocs::study::batch::{shard_jobs, Shard};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use util::{ok, rocs_with_path};

fn scratch(name: &str) -> PathBuf {
    util::scratch(&format!("slurm_{name}"))
}

fn rocs(args: &[&str], dir: &Path) -> Output {
    // An empty directory as PATH: no sbatch, whatever the machine has installed.
    let empty = dir.join("empty-path");
    std::fs::create_dir_all(&empty).unwrap();
    rocs_with_path(args, dir, &empty)
}

fn read(path: PathBuf) -> String {
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

const SPACE: &str =
    "[[parameter]]\npath = \"rail.bending_stiffness\"\nname = \"EI\"\nrange_pct = 20\n\n\
[[parameter]]\npath = \"pantograph.masses[0]\"\nname = \"m1\"\nrange_pct = 20\n";

/// A small Sobol study: 8 × (2 + 2) = 32 runs of a short line.
const STUDY: [&str; 15] = util::SMALL_SOBOL;
const JOBS: usize = 32;

fn slurm_args<'a>(options: &[&'a str], out: &'a str) -> Vec<&'a str> {
    let mut args = vec!["slurm"];
    args.extend(options);
    args.push("--");
    args.extend(STUDY);
    args.extend(["--out", out]);
    args
}

#[test]
fn the_array_script_runs_each_shard_resumably_and_the_merge_waits_for_it() {
    let dir = scratch("script");
    std::fs::write(dir.join("space.toml"), SPACE).unwrap();
    let stdout = ok(rocs(
        &slurm_args(
            &[
                "--shards",
                "4",
                "--cpus-per-task",
                "3",
                "--partition",
                "short",
                "--account",
                "proj1",
                "--time",
                "00:30:00",
                "--mem",
                "1G",
            ],
            "study",
        ),
        &dir,
    ));
    let array = read(dir.join("study/rocs-slurm.sh"));
    let merge = read(dir.join("study/rocs-slurm-merge.sh"));
    let exe = std::fs::canonicalize(env!("CARGO_BIN_EXE_rocs")).unwrap();
    let out = std::fs::canonicalize(dir.join("study")).unwrap();
    for line in [
        "#SBATCH --array=0-3\n",
        "#SBATCH --cpus-per-task=3\n",
        "#SBATCH --partition=short\n",
        "#SBATCH --account=proj1\n",
        "#SBATCH --time=00:30:00\n",
        "#SBATCH --mem=1G\n",
        "#SBATCH --requeue\n",
        &format!("ROCS={}\n", exe.display()),
        &format!("OUT={}\n", out.display()),
    ] {
        assert!(array.contains(line), "no {line:?} in\n{array}");
    }
    let task = array
        .lines()
        .find(|l| l.starts_with("exec "))
        .expect("a task line");
    for part in [
        "\"$ROCS\" sensitivity --space space.toml -n 8",
        "--set line.n_spans=8",
        "--shard \"$K/4\"",
        "--resume",
        "--threads \"${SLURM_CPUS_PER_TASK:-3}\"",
        "--out \"$OUT/shard-$K\"",
    ] {
        assert!(task.contains(part), "no {part:?} in {task}");
    }
    assert_eq!(task.matches("--out").count(), 1, "{task}");
    assert!(array.contains("K=${SLURM_ARRAY_TASK_ID:?"), "{array}");
    assert!(
        merge.contains("exec \"$ROCS\" merge --out \"$OUT\" \"$OUT\"/shard-*\n"),
        "{merge}"
    );
    assert!(!merge.contains("--array"), "{merge}");
    // Without --submit: the exact commands, the merge depending on the array.
    assert!(
        stdout.contains(&format!(
            "jobid=$(sbatch --parsable {}/rocs-slurm.sh | cut -d';' -f1)",
            out.display()
        )),
        "{stdout}"
    );
    assert!(
        stdout.contains(&format!(
            "sbatch --dependency=afterok:$jobid {}/rocs-slurm-merge.sh",
            out.display()
        )),
        "{stdout}"
    );
    assert!(dir.join("study/slurm-logs").is_dir());
    // The scripts are valid shell.
    for s in ["rocs-slurm.sh", "rocs-slurm-merge.sh"] {
        let check = Command::new("bash")
            .arg("-n")
            .arg(dir.join("study").join(s))
            .output();
        if let Ok(check) = check {
            assert!(check.status.success(), "{s}: bash -n failed");
        }
    }
}

#[test]
fn script_option_and_defaults() {
    let dir = scratch("defaults");
    std::fs::write(dir.join("space.toml"), SPACE).unwrap();
    ok(rocs(
        &slurm_args(
            &[
                "--shards",
                "2",
                "--script",
                "jobs/run.sh",
                "--max-running",
                "1",
            ],
            "study",
        ),
        &dir,
    ));
    let array = read(dir.join("jobs/run.sh"));
    assert!(dir.join("jobs/run-merge.sh").is_file());
    for line in [
        "#SBATCH --array=0-1%1\n",
        "#SBATCH --cpus-per-task=2\n",
        "#SBATCH --mem=2G\n",
        "#SBATCH --time=02:00:00\n",
        "#SBATCH --job-name=rocs-sensitivity\n",
    ] {
        assert!(array.contains(line), "no {line:?} in\n{array}");
    }
    assert!(!array.contains("--partition"), "{array}");
}

#[cfg(unix)]
#[test]
fn submit_runs_sbatch_for_the_array_then_the_merge_with_a_dependency() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("submit");
    std::fs::write(dir.join("space.toml"), SPACE).unwrap();
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let log = dir.join("sbatch.log");
    // A stand-in sbatch: records its arguments, answers job ids 41, 42 (with a cluster name).
    let fake = format!(
        "#!/bin/sh\necho \"$*\" >> '{log}'\nn=$(wc -l < '{log}')\necho \"$((40 + n));testcluster\"\n",
        log = log.display()
    );
    std::fs::write(bin.join("sbatch"), fake).unwrap();
    std::fs::set_permissions(bin.join("sbatch"), std::fs::Permissions::from_mode(0o755)).unwrap();
    let path = format!("{}:/usr/bin:/bin", bin.display());
    let stdout = ok(rocs_with_path(
        &slurm_args(&["--shards", "3", "--submit"], "study"),
        &dir,
        Path::new(&path),
    ));
    assert!(stdout.contains("submitted array job 41"), "{stdout}");
    assert!(stdout.contains("submitted merge job 42"), "{stdout}");
    let calls = read(log);
    let calls: Vec<&str> = calls.lines().collect();
    assert_eq!(calls.len(), 2, "{calls:?}");
    assert!(
        calls[0].starts_with("--parsable ") && calls[0].ends_with("/study/rocs-slurm.sh"),
        "{calls:?}"
    );
    assert!(
        calls[1].starts_with("--parsable --dependency=afterok:41 ")
            && calls[1].ends_with("/study/rocs-slurm-merge.sh"),
        "{calls:?}"
    );
}

#[test]
fn submit_without_sbatch_fails_with_status_2_naming_the_script() {
    let dir = scratch("no_sbatch");
    std::fs::write(dir.join("space.toml"), SPACE).unwrap();
    let out = rocs(&slurm_args(&["--shards", "3", "--submit"], "study"), &dir);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    let script = std::fs::canonicalize(dir.join("study/rocs-slurm.sh")).unwrap();
    assert!(stderr.contains("sbatch not found"), "{stderr}");
    assert!(
        stderr.contains(&script.display().to_string()),
        "{stderr} should name {}",
        script.display()
    );
}

#[test]
fn bad_studies_are_refused_before_anything_is_written() {
    let dir = scratch("bad");
    std::fs::write(dir.join("space.toml"), SPACE).unwrap();
    let cases: [(&[&str], &str); 6] = [
        (&["slurm", "--shards", "2", "--", "simulate"], "sweep"),
        (
            &["slurm", "--shards", "2", "--", "sensitivity", "-n", "8"],
            "--out",
        ),
        (
            &[
                "slurm", "--shards", "2", "--", "sweep", "--out", "o", "--shard", "0/2",
            ],
            "--shard",
        ),
        (
            &[
                "slurm",
                "--shards",
                "2",
                "--",
                "sweep",
                "--out",
                "o",
                "--threads",
                "4",
            ],
            "--threads",
        ),
        (
            &[
                "slurm", "--shards", "2", "--", "sweep", "--out", "o", "--bogus",
            ],
            "--bogus",
        ),
        (
            &["slurm", "--shards", "0", "--", "sweep", "--out", "o"],
            "--shards",
        ),
    ];
    for (args, needle) in cases {
        let out = rocs(args, &dir);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!dir.join("o").exists(), "{args:?} wrote outputs");
    }
    // A bad setting of the study itself is caught here too, not on the cluster.
    let out = rocs(
        &[
            "slurm",
            "--shards",
            "2",
            "--",
            "sweep",
            "--out",
            "o",
            "--set",
            "rail.nope=1",
        ],
        &dir,
    );
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn shard_sizes_add_up() {
    for jobs in [0, 1, 5, 32, 46_080] {
        for count in [1, 3, 7, 64] {
            let total: usize = (0..count)
                .map(|index| shard_jobs(jobs, Shard { index, count }))
                .sum();
            assert_eq!(total, jobs, "{jobs} jobs in {count} shards");
            for index in 0..count {
                let n = (0..jobs).filter(|j| j % count == index).count();
                assert_eq!(shard_jobs(jobs, Shard { index, count }), n);
            }
        }
    }
}

/// Runs shard K/N of the study locally into study/shard-K, as an array task would.
fn run_shard(dir: &Path, k: usize, n: usize) {
    let shard = format!("{k}/{n}");
    let out = format!("study/shard-{k}");
    let mut args: Vec<&str> = STUDY.to_vec();
    args.extend(["--shard", &shard, "--resume", "--out", &out]);
    ok(rocs(&args, dir));
}

fn journal(dir: &Path, k: usize, n: usize) -> PathBuf {
    dir.join(format!("study/shard-{k}/journal-shard-{k}-of-{n}.jsonl"))
}

#[test]
fn resubmit_failed_finds_missing_and_incomplete_shards() {
    let dir = scratch("resubmit");
    std::fs::write(dir.join("space.toml"), SPACE).unwrap();
    let n = 4;
    for k in 0..n {
        run_shard(&dir, k, n);
    }
    let resubmit = |dir: &Path| {
        rocs(
            &slurm_args(&["--shards", "4", "--resubmit-failed"], "study"),
            dir,
        )
    };
    // All complete: nothing to do, only the merge script.
    let stdout = ok(resubmit(&dir));
    assert!(stdout.contains("nothing to resubmit"), "{stdout}");
    assert!(!dir.join("study/rocs-slurm.sh").exists(), "{stdout}");
    assert!(stdout.contains("rocs-slurm-merge.sh"), "{stdout}");

    // Shard 1 killed after two runs, mid-line; shard 3's journal lost.
    let j1 = journal(&dir, 1, n);
    let text = read(j1.clone());
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines.len(),
        1 + shard_jobs(JOBS, Shard { index: 1, count: n })
    );
    let cut = format!(
        "{}\n{}\n{}\n{}",
        lines[0],
        lines[1],
        lines[2],
        &lines[3][..20]
    );
    std::fs::write(&j1, cut).unwrap();
    std::fs::remove_file(journal(&dir, 3, n)).unwrap();
    // Shard 2 complete but with a duplicated record: still complete, not over-counted.
    let j2 = journal(&dir, 2, n);
    let mut text2 = read(j2.clone());
    let dup = text2.lines().nth(1).unwrap().to_string();
    text2.push_str(&dup);
    text2.push('\n');
    std::fs::write(&j2, text2).unwrap();

    let stdout = ok(resubmit(&dir));
    assert!(stdout.contains("shard 1: 2 of 8 runs"), "{stdout}");
    assert!(stdout.contains("shard 3: no journal"), "{stdout}");
    assert!(
        !stdout.contains("shard 0:") && !stdout.contains("shard 2:"),
        "{stdout}"
    );
    assert!(
        stdout.contains("resubmitting 2 of 4 shards: 1,3"),
        "{stdout}"
    );
    let array = read(dir.join("study/rocs-slurm.sh"));
    assert!(array.contains("#SBATCH --array=1,3\n"), "{array}");
    assert!(stdout.contains("--dependency=afterok:$jobid"), "{stdout}");
    // The journal was only read.
    assert!(read(j1).ends_with(&lines[3][..20]));

    // Running what the array would run completes the study; a merge then succeeds.
    run_shard(&dir, 1, n);
    run_shard(&dir, 3, n);
    assert!(ok(resubmit(&dir)).contains("nothing to resubmit"));
    let inputs: Vec<String> = (0..n).map(|k| format!("study/shard-{k}")).collect();
    let mut merge = vec!["merge", "--out", "study"];
    merge.extend(inputs.iter().map(String::as_str));
    ok(rocs(&merge, &dir));
    assert!(dir.join("study/indices.csv").is_file());
}

#[test]
fn resubmit_failed_refuses_journals_of_another_study() {
    let dir = scratch("resubmit_other");
    std::fs::write(dir.join("space.toml"), SPACE).unwrap();
    run_shard(&dir, 0, 2);
    // The same directory, but the study given now has another (scrambled) design. An
    // analysis-only option such as the bootstrap --seed would not make it another study.
    let mut args = vec!["slurm", "--shards", "2", "--resubmit-failed", "--"];
    args.extend(STUDY);
    args.extend(["--out", "study", "--scramble", "7"]);
    let out = rocs(&args, &dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("another study") && stderr.contains("journal-shard-0-of-2.jsonl"),
        "{stderr}"
    );
    // A journal started by another rocs version: its task would be refused on --resume, so
    // the resubmission is refused here, naming both versions.
    let j = journal(&dir, 0, 2);
    let original = read(j.clone());
    let this = format!("\"rocs_version\":\"{}\"", env!("CARGO_PKG_VERSION"));
    assert!(original.contains(&this));
    std::fs::write(
        &j,
        original.replacen(&this, "\"rocs_version\":\"0.0.1\"", 1),
    )
    .unwrap();
    let out = rocs(
        &slurm_args(&["--shards", "2", "--resubmit-failed"], "study"),
        &dir,
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "was started by rocs 0.0.1 and this is rocs {}",
            env!("CARGO_PKG_VERSION")
        )),
        "{stderr}"
    );
    std::fs::write(&j, &original).unwrap();
    // A damaged journal (not just a torn last line) is named too.
    let text = read(j.clone()).replacen("{\"job\"", "{\"jxb\"", 1);
    std::fs::write(&j, text).unwrap();
    let out = rocs(
        &slurm_args(&["--shards", "2", "--resubmit-failed"], "study"),
        &dir,
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("corrupt record"), "{stderr}");
}

/// Values a hostile or careless user could give: command substitution, backticks, quotes,
/// spaces, a comment sign, a glob.
const HOSTILE: &str = "h $(touch injected) `touch injected` 'q' \"d\" ; #c *";

#[test]
fn r10_7_control_characters_in_script_values_are_refused_before_anything_is_written() {
    let dir = scratch("control");
    std::fs::write(dir.join("space.toml"), SPACE).unwrap();
    let cases: [(&[&str], &str); 5] = [
        (&["--shards", "2"], "out\ntouch injected #"),
        (&["--shards", "2", "--job-name", "a\nb"], "o"),
        (
            &[
                "--shards",
                "2",
                "--sbatch-option",
                "--qos=x\ntouch injected",
            ],
            "o",
        ),
        (&["--shards", "2", "--partition", "p\rq"], "o"),
        (&["--shards", "2", "--mem", "1G\u{1b}"], "o"),
    ];
    for (options, out) in cases {
        let res = rocs(&slurm_args(options, out), &dir);
        let stderr = String::from_utf8_lossy(&res.stderr);
        assert_eq!(res.status.code(), Some(2), "{options:?} {out:?}: {stderr}");
        assert!(stderr.contains("control characters"), "{stderr}");
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .filter(|n| n != "space.toml" && n != "empty-path")
            .collect();
        assert!(left.is_empty(), "{options:?} wrote {left:?}");
    }
}

#[cfg(unix)]
#[test]
fn r10_7_hostile_values_are_quoted_and_nothing_is_injected_when_the_scripts_run() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("hostile");
    // The space file's name and the output directory are hostile too.
    let space = format!("space {HOSTILE}.toml");
    std::fs::write(dir.join(&space), SPACE).unwrap();
    let out = format!("out {HOSTILE}");
    let mut args = vec![
        "slurm",
        "--shards",
        "2",
        "--job-name",
        HOSTILE,
        "--partition",
        HOSTILE,
        "--sbatch-option",
        "--comment=$(touch injected) #x",
        "--",
        "sweep",
        "--space",
        &space,
        "--steps",
        "3",
        "--speed",
        "120",
        "--set",
        "line.n_spans=8",
        "--set",
        "evaluation.first_span=3",
        "--set",
        "evaluation.last_span=6",
        "--out",
    ];
    args.push(&out);
    ok(rocs(&args, &dir));
    let study = dir.join(&out);
    let array = read(study.join("rocs-slurm.sh"));
    let merge = read(study.join("rocs-slurm-merge.sh"));
    // sbatch's own escaping in #SBATCH lines; the comment sign cannot cut a line short.
    assert!(
        array.contains("#SBATCH --comment=$(touch\\ injected)\\ \\#x\n"),
        "{array}"
    );
    assert!(
        array.contains("#SBATCH --job-name=h\\ $(touch\\ injected)"),
        "{array}"
    );
    // Comments show the output directory shell-quoted.
    for line in array
        .lines()
        .chain(merge.lines())
        .filter(|l| l.starts_with("# "))
    {
        assert!(
            !line.contains(&out) || line.contains(&format!("'{}", dir.display())),
            "{line}"
        );
    }
    for s in [
        &study.join("rocs-slurm.sh"),
        &study.join("rocs-slurm-merge.sh"),
    ] {
        let check = Command::new("bash").arg("-n").arg(s).output().unwrap();
        assert!(check.status.success(), "bash -n {}", s.display());
    }
    // Stand-ins for every command an injection would run: each leaves a mark.
    let bin = dir.join("fake-bin");
    std::fs::create_dir_all(&bin).unwrap();
    let marks = dir.join("marks.log");
    for c in ["touch", "hostname", "q", "d", "c", "h", "srun"] {
        let f = bin.join(c);
        std::fs::write(
            &f,
            format!("#!/bin/sh\necho \"{c} $*\" >> '{}'\n", marks.display()),
        )
        .unwrap();
        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    let path = format!("{}:/usr/bin:/bin", bin.display());
    // Run both tasks of the array, then the merge, as Slurm would (from the --chdir).
    for k in ["0", "1"] {
        let run = Command::new("bash")
            .arg(study.join("rocs-slurm.sh"))
            .current_dir(&dir)
            .env("PATH", &path)
            .env("SLURM_ARRAY_TASK_ID", k)
            .env("SLURM_CPUS_PER_TASK", "1")
            .env("SLURMD_NODENAME", "node")
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "task {k}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
    }
    let run = Command::new("bash")
        .arg(study.join("rocs-slurm-merge.sh"))
        .current_dir(&dir)
        .env("PATH", &path)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "merge: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        study.join("sweep.csv").is_file(),
        "the study ran with the hostile names intact"
    );
    assert!(!marks.exists(), "commands were injected: {}", read(marks));
    let injected: Vec<_> = walk(&dir)
        .into_iter()
        .filter(|p| p.ends_with("injected"))
        .collect();
    assert!(injected.is_empty(), "{injected:?}");
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut all = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            all.extend(walk(&p));
        }
        all.push(p);
    }
    all
}
