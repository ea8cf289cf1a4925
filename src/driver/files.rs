//! The files a model reads (`table("force.csv")`), from disk relative to the model's
//! directory, each read once per session: a design study that re-evaluates the model
//! hundreds of times reads its tables once.

use crate::eval::Files;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Mutex;

pub struct DiskFiles {
    base_dir: Option<PathBuf>,
    /// Each path as written in the model, with what reading it gave (a failure too: the
    /// same message every run).
    cache: Mutex<HashMap<String, Result<String, String>>>,
}

impl DiskFiles {
    pub fn new(base_dir: Option<PathBuf>) -> DiskFiles {
        DiskFiles {
            base_dir,
            cache: Mutex::new(HashMap::new()),
        }
    }
}

impl Files for DiskFiles {
    fn read(&self, path: &str) -> Result<String, String> {
        // A poisoned lock only means another run panicked mid-insert: the map is still a
        // valid cache of whole entries.
        let mut cache = self.cache.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(r) = cache.get(path) {
            return r.clone();
        }
        let full = match &self.base_dir {
            Some(d) => d.join(path),
            None => PathBuf::from(path),
        };
        let r = std::fs::read_to_string(&full).map_err(|e| e.to_string());
        cache.insert(path.to_string(), r.clone());
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_is_read_once_per_session() {
        let dir = std::env::temp_dir().join(format!("vib-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).ok();
        let p = dir.join("t.csv");
        std::fs::write(&p, "0,1\n").ok();
        let files = DiskFiles::new(Some(dir.clone()));
        assert_eq!(files.read("t.csv").as_deref(), Ok("0,1\n"));
        // Changed on disk: the session keeps what it read.
        std::fs::write(&p, "0,2\n").ok();
        assert_eq!(files.read("t.csv").as_deref(), Ok("0,1\n"));
        assert!(files.read("missing.csv").is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
