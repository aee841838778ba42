//! What a benchmark ran on: CPU, cores, the SIMD path, the source revision
//! and the date, recorded with every result.

use serde::Serialize;
use std::process::Command;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Machine {
    /// `model name` of /proc/cpuinfo, or "unknown".
    pub cpu: String,
    /// Logical cores available to this process.
    pub cores: usize,
    /// The clock /proc/cpuinfo reports for the first core (on a VM, often
    /// the nominal one); `None` where there is no /proc/cpuinfo.
    pub cpu_mhz: Option<f64>,
    /// The instruction set the `simd` engine picks (`sphere info --cpu`).
    pub isa: String,
    pub f32_lanes: usize,
    pub f64_lanes: usize,
    pub os: String,
    /// HEAD of the source tree this binary was built from, read when the
    /// benchmark runs (`None` outside a git checkout).
    pub git_sha: Option<String>,
    /// Whether that tree had uncommitted changes.
    pub git_dirty: Option<bool>,
    /// UTC, ISO 8601, when the benchmark started.
    pub date: String,
    pub sphere_version: String,
}

impl Machine {
    pub fn detect() -> Machine {
        let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        let field = |name: &str| {
            cpuinfo.lines().find_map(|l| {
                let (k, v) = l.split_once(':')?;
                (k.trim() == name).then(|| v.trim().to_string())
            })
        };
        let isa = crate::simd::Isa::choose();
        let (f32_lanes, f64_lanes) = isa.lanes();
        let (git_sha, git_dirty) = git();
        Machine {
            cpu: field("model name").unwrap_or_else(|| "unknown".into()),
            cores: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
            cpu_mhz: field("cpu MHz").and_then(|v| v.parse().ok()),
            isa: isa.name().to_string(),
            f32_lanes,
            f64_lanes,
            os: format!("{} {}", std::env::consts::OS, std::env::consts::ARCH),
            git_sha,
            git_dirty,
            date: utc_now(),
            sphere_version: env!("CARGO_PKG_VERSION").to_string(),
        }
    }

    /// One line for the head of the table.
    pub fn summary(&self) -> String {
        let git = match (&self.git_sha, self.git_dirty) {
            (Some(sha), Some(true)) => format!("git {}+dirty", &sha[..sha.len().min(10)]),
            (Some(sha), _) => format!("git {}", &sha[..sha.len().min(10)]),
            _ => "no git revision".into(),
        };
        let mhz = self.cpu_mhz.map(|m| format!(" at {:.2} GHz", m / 1000.0)).unwrap_or_default();
        format!("{}{mhz}, {} cores, simd path {}, {git}, {}", self.cpu, self.cores, self.isa, self.date)
    }
}

fn git() -> (Option<String>, Option<bool>) {
    let dir = env!("CARGO_MANIFEST_DIR");
    let run = |args: &[&str]| {
        let out = Command::new("git").arg("-C").arg(dir).args(args).output().ok()?;
        out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
    };
    let sha = run(&["rev-parse", "HEAD"]);
    let dirty =
        sha.as_ref().and_then(|_| run(&["status", "--porcelain", "--untracked-files=no"])).map(|s| !s.is_empty());
    (sha, dirty)
}

/// The current time, UTC, as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    iso8601(secs)
}

/// Seconds since 1970 as `YYYY-MM-DDTHH:MM:SSZ` (Howard Hinnant's
/// days-to-civil algorithm).
pub fn iso8601(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem / 60 % 60, rem % 60)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates() {
        assert_eq!(iso8601(0), "1970-01-01T00:00:00Z");
        // 2000-02-29 12:34:56 UTC, a leap day.
        assert_eq!(iso8601(951_827_696), "2000-02-29T12:34:56Z");
        assert_eq!(iso8601(1_767_225_599), "2025-12-31T23:59:59Z");
    }

    #[test]
    fn detects_something() {
        let m = Machine::detect();
        assert!(m.cores >= 1);
        assert!(!m.isa.is_empty());
        assert!(m.summary().contains("simd path"));
    }
}
