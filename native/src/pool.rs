//! The parallel runs of `aaubot matrix` and `aaubot push`: jobs handed out to `threads`
//! workers, one progress line per finished job written as it finishes, results in job order.

use std::io::Write;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Runs `work` on every job, `threads` at a time. `line` says what a finished job gives for its
/// progress line, written to `progress` with its position (`{label} {n}/{total}: {line}`).
pub fn run_jobs<J: Sync, R: Send>(
    jobs: &[J],
    threads: usize,
    label: &str,
    work: impl Fn(&J) -> Result<R, String> + Sync,
    line: impl Fn(&J, &Result<R, String>) -> String + Sync,
    progress: &mut dyn Write,
) -> Result<Vec<Result<R, String>>, String> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<R, String>>>> =
        Mutex::new((0..jobs.len()).map(|_| None).collect());
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, jobs.len().max(1)) {
            let tx = tx.clone();
            let (next, results, work, line) = (&next, &results, &work, &line);
            scope.spawn(move || {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = jobs.get(k) else { break };
                    let r = work(job);
                    let _ = tx.send(line(job, &r));
                    if let Ok(mut all) = results.lock() {
                        all[k] = Some(r);
                    }
                }
            });
        }
        drop(tx);
        for (n, text) in rx.iter().enumerate() {
            let _ = writeln!(progress, "{label} {}/{}: {text}", n + 1, jobs.len());
        }
    });
    Ok(results
        .into_inner()
        .map_err(|_| format!("a {label} worker panicked"))?
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err("not run".into())))
        .collect())
}
