//! How an image was made, carried in its EXR header: the renderer and its
//! source revision, the scene file's SHA-256, the engine, precision and
//! culling, and every render setting. `tools/sphere-tools compare` reads
//! them back and says which differ from the reference's before any figure
//! (a soft-shadow render against a hard-shadow reference, spp 1 against 3),
//! and a researcher can tell months later what an EXR is.
//!
//! Each item is a text attribute named `sphere:KEY` (`exrheader` lists them);
//! values are the scene format's spellings (`soft`, `course`), numbers and
//! lists as JSON. The reference renderer writes the keys it shares.

use crate::engine::RenderOptions;
use crate::settings::Settings;
use sha2::{Digest, Sha256};

/// The prefix of every attribute this module writes.
pub const PREFIX: &str = "sphere:";

/// The attributes of one image, in order, without the prefix.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Provenance {
    pub attributes: Vec<(String, String)>,
}

impl Provenance {
    /// What a render of the scene named `scene` (its file's [`sha256_hex`]
    /// in `scene_sha256` when it came from a file) with `settings` and
    /// `options` records.
    pub fn of_render(settings: &Settings, options: &RenderOptions, scene: &str, scene_sha256: Option<String>) -> Self {
        let mut attributes = vec![
            ("renderer".to_string(), format!("sphere {}", env!("CARGO_PKG_VERSION"))),
            ("revision".to_string(), revision()),
            ("scene".to_string(), scene.to_string()),
        ];
        if let Some(hash) = scene_sha256 {
            attributes.push(("scene_sha256".to_string(), hash));
        }
        attributes.extend([
            ("engine".to_string(), options.engine.clone()),
            ("precision".to_string(), options.precision.name().to_string()),
            ("culling".to_string(), options.culling.name().to_string()),
            ("specialize".to_string(), options.specialize.to_string()),
        ]);
        if let serde_json::Value::Object(fields) = settings.to_json() {
            for (key, value) in fields {
                let text = match value {
                    serde_json::Value::String(s) => s,
                    other => other.to_string(),
                };
                attributes.push((key, text));
            }
        }
        Provenance { attributes }
    }

    /// The value of `key` (without the prefix), if recorded.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.attributes.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }
}

/// The SHA-256 of `bytes` as 64 lower-case hex digits (what the reference
/// manifest's `scene_sha256` holds).
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// The source revision: `SPHERE_REVISION` when the build was given it,
/// otherwise the commit the source folder's HEAD names, read from its git
/// files (a `git` process and its status would add milliseconds to every
/// render; uncommitted changes are therefore not marked), or `unknown`.
pub fn revision() -> String {
    if let Some(rev) = option_env!("SPHERE_REVISION") {
        return rev.to_string();
    }
    git_head(std::path::Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap_or_else(|| "unknown".to_string())
}

/// The commit HEAD names in the checkout at `dir`: `.git` may be a folder
/// or, in a worktree, a file naming one (whose `commondir` holds the
/// branches); a branch is a loose ref or a line of `packed-refs`.
fn git_head(dir: &std::path::Path) -> Option<String> {
    let read = |p: &std::path::Path| std::fs::read_to_string(p).ok().map(|s| s.trim().to_string());
    let dot_git = dir.join(".git");
    let git_dir = if dot_git.is_file() { dir.join(read(&dot_git)?.strip_prefix("gitdir:")?.trim()) } else { dot_git };
    let common = read(&git_dir.join("commondir")).map_or_else(|| git_dir.clone(), |c| git_dir.join(c));
    let head = read(&git_dir.join("HEAD"))?;
    let Some(name) = head.strip_prefix("ref:").map(str::trim) else { return Some(head) };
    read(&git_dir.join(name)).or_else(|| read(&common.join(name))).or_else(|| {
        read(&common.join("packed-refs"))?
            .lines()
            .find_map(|line| line.strip_suffix(name).map(|sha| sha.trim().to_string()))
    })
}

/// `s` in the printable ASCII an EXR text attribute holds everywhere: other
/// characters become `\u{..}` escapes.
pub fn ascii(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_graphic() || c == ' ' { c.to_string() } else { c.escape_unicode().to_string() })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_of_known_texts() {
        assert_eq!(sha256_hex(b""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
        assert_eq!(sha256_hex(b"abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    }

    #[test]
    fn every_setting_and_option_is_recorded() {
        let settings = Settings { spp: 3, shadows: crate::settings::Shadows::Soft { k: 8.0 }, ..Settings::default() };
        let options = RenderOptions { engine: "baseline".into(), ..RenderOptions::default() };
        let p = Provenance::of_render(&settings, &options, "s.json", Some(sha256_hex(b"abc")));
        for (key, value) in [
            ("engine", "baseline"),
            ("precision", "f64"),
            ("spp", "3"),
            ("shadows", "soft"),
            ("soft_k", "8.0"),
            ("epsilon", "0.0001"),
            ("rotation_convention", "course"),
            ("stepping", &settings.stepping.name()),
            ("culling", options.culling.name()),
            ("scene", "s.json"),
        ] {
            assert_eq!(p.get(key), Some(value), "{key}");
        }
        assert_eq!(p.get("scene_sha256").map(str::len), Some(64));
        assert!(p.get("revision").is_some_and(|r| !r.is_empty()));
        for key in settings.to_json().as_object().unwrap().keys() {
            assert!(p.get(key).is_some(), "setting {key} is not recorded");
        }
    }

    #[test]
    fn the_revision_is_the_commit_git_names() {
        let dir = env!("CARGO_MANIFEST_DIR");
        let out = std::process::Command::new("git").args(["-C", dir, "rev-parse", "HEAD"]).output();
        if let Some(out) = out.ok().filter(|o| o.status.success()) {
            assert_eq!(git_head(dir.as_ref()), Some(String::from_utf8_lossy(&out.stdout).trim().to_string()));
        }
    }

    #[test]
    fn text_outside_printable_ascii_is_escaped() {
        assert_eq!(ascii("scènes/a b.json"), "sc\\u{e8}nes/a b.json");
        assert_eq!(ascii("a\nb"), "a\\u{a}b");
    }
}
