//! The training log: one JSON object per iteration (JSON lines), appended as the run goes and
//! cut back to the checkpoint when a run resumes, so the log always matches the networks.

use super::losses::Term;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationLog {
    /// 1-based: the number of iterations done after this one.
    pub iteration: usize,
    pub epoch: usize,
    pub lr: f64,
    pub bn_momentum: f64,
    pub seconds: f64,
    /// Each loss term before weighting, the weighted total, and the discriminator's numbers.
    pub losses: BTreeMap<String, f64>,
    /// Seconds per stage of the iteration (where the time goes).
    #[serde(default)]
    pub stages: BTreeMap<String, f64>,
}

impl IterationLog {
    /// The unweighted value of a loss term (NaN when the iteration did not compute it).
    pub fn term(&self, term: Term) -> f64 {
        self.losses.get(term.name()).copied().unwrap_or(f64::NAN)
    }

    /// The weighted total the generator stepped on.
    pub fn total(&self) -> f64 {
        self.losses.get(TOTAL).copied().unwrap_or(f64::NAN)
    }
}

/// The key of the weighted total among the logged losses.
pub const TOTAL: &str = "total";

pub struct TrainLog {
    pub(crate) path: PathBuf,
}

impl TrainLog {
    /// Opens `path`, keeping the records of iterations up to `keep_until` (0 empties it).
    pub fn open(path: &Path, keep_until: usize) -> Result<TrainLog> {
        let kept: Vec<IterationLog> = if path.exists() && keep_until > 0 {
            read(path)?.into_iter().filter(|r| r.iteration <= keep_until).collect()
        } else {
            Vec::new()
        };
        let mut text = String::new();
        for r in &kept {
            text.push_str(&serde_json::to_string(r).map_err(|e| Error::Network(e.to_string()))?);
            text.push('\n');
        }
        std::fs::write(path, text).map_err(|e| Error::io(path, e))?;
        Ok(TrainLog { path: path.to_path_buf() })
    }

    pub fn append(&self, record: &IterationLog) -> Result<()> {
        let mut f = std::fs::OpenOptions::new().append(true).open(&self.path).map_err(|e| Error::io(&self.path, e))?;
        let line = serde_json::to_string(record).map_err(|e| Error::Network(e.to_string()))?;
        writeln!(f, "{line}").map_err(|e| Error::io(&self.path, e))
    }
}

/// Every record of a log file; a torn last line (a run killed mid-write) is ignored.
pub fn read(path: &Path) -> Result<Vec<IterationLog>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let mut out = Vec::with_capacity(lines.len());
    for (i, line) in lines.iter().enumerate() {
        match serde_json::from_str(line) {
            Ok(r) => out.push(r),
            Err(_) if i + 1 == lines.len() => break,
            Err(e) => {
                return Err(Error::Parse { path: path.display().to_string(), message: format!("line {}: {e}", i + 1) })
            }
        }
    }
    Ok(out)
}

/// Per loss name, (iteration, value) pairs: the series a plot draws.
pub fn series(records: &[IterationLog]) -> BTreeMap<String, Vec<(usize, f64)>> {
    let mut out: BTreeMap<String, Vec<(usize, f64)>> = BTreeMap::new();
    for r in records {
        for (k, v) in &r.losses {
            out.entry(k.clone()).or_default().push((r.iteration, *v));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(i: usize) -> IterationLog {
        IterationLog {
            iteration: i,
            epoch: 0,
            lr: 1e-4,
            bn_momentum: 0.1,
            seconds: 1.0,
            losses: [("fit".to_string(), i as f64)].into(),
            stages: BTreeMap::new(),
        }
    }

    #[test]
    fn reopening_cuts_back_to_the_checkpoint_and_ignores_a_torn_line() {
        let dir = std::env::temp_dir().join(format!("mh-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("log.jsonl");
        let log = TrainLog::open(&path, 0).unwrap();
        for i in 1..=5 {
            log.append(&record(i)).unwrap();
        }
        std::fs::OpenOptions::new().append(true).open(&path).unwrap().write_all(b"{\"iteration\": 6, \"ep").unwrap();
        assert_eq!(read(&path).unwrap().len(), 5);
        TrainLog::open(&path, 3).unwrap();
        let back = read(&path).unwrap();
        assert_eq!(back, vec![record(1), record(2), record(3)]);
        assert_eq!(series(&back)["fit"], vec![(1, 1.0), (2, 2.0), (3, 3.0)]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
