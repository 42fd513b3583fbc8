//! What the viewer ships and finds: the Panda's meshes (embedded) and meshcat's browser
//! files (from the pinned `meshcat` wheel in the project's venv).

use std::path::{Path, PathBuf};

use crate::error::{Result, ViewerError};

/// The Panda's visual meshes, keyed by the file names `panda_spherized.urdf` uses
/// (Franka Emika's `franka_description`, Apache-2.0: `viewer/assets/panda/`), gzipped:
/// the OBJ text is 9.5 MB and 2.6 MB compressed, and the repository travels to the lent
/// GPU machines under a size limit (`cargo xtask device-kit`).
const PANDA_MESHES: &[(&str, &[u8])] = &[
    (
        "meshes/collision/link0.obj",
        include_bytes!("../assets/panda/meshes/collision/link0.obj.gz"),
    ),
    (
        "meshes/visual/link1.obj",
        include_bytes!("../assets/panda/meshes/visual/link1.obj.gz"),
    ),
    (
        "meshes/visual/link2.obj",
        include_bytes!("../assets/panda/meshes/visual/link2.obj.gz"),
    ),
    (
        "meshes/visual/link3.obj",
        include_bytes!("../assets/panda/meshes/visual/link3.obj.gz"),
    ),
    (
        "meshes/visual/link4.obj",
        include_bytes!("../assets/panda/meshes/visual/link4.obj.gz"),
    ),
    (
        "meshes/visual/link5.obj",
        include_bytes!("../assets/panda/meshes/visual/link5.obj.gz"),
    ),
    (
        "meshes/visual/link6.obj",
        include_bytes!("../assets/panda/meshes/visual/link6.obj.gz"),
    ),
    (
        "meshes/collision/link7.obj",
        include_bytes!("../assets/panda/meshes/collision/link7.obj.gz"),
    ),
    (
        "meshes/visual/hand.obj",
        include_bytes!("../assets/panda/meshes/visual/hand.obj.gz"),
    ),
    (
        "meshes/visual/finger.obj",
        include_bytes!("../assets/panda/meshes/visual/finger.obj.gz"),
    ),
];

/// The embedded OBJ text of a URDF mesh `filename`, if this build ships it (unpacked
/// once, at the first call).
///
/// ```
/// assert!(ambient_viewer::assets::mesh("meshes/visual/hand.obj").unwrap().contains("\nv "));
/// assert!(ambient_viewer::assets::mesh("meshes/visual/nope.obj").is_none());
/// ```
pub fn mesh(filename: &str) -> Option<&'static str> {
    static TEXT: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
    let name = filename.strip_prefix("package://").unwrap_or(filename);
    let k = PANDA_MESHES.iter().position(|(n, _)| name.ends_with(n))?;
    let text = TEXT.get_or_init(|| {
        PANDA_MESHES
            .iter()
            .map(|(n, gz)| {
                let mut out = String::new();
                std::io::Read::read_to_string(&mut flate2::read::GzDecoder::new(*gz), &mut out)
                    // Built into the binary and unpacked by a test: not user input.
                    .unwrap_or_else(|e| panic!("the embedded {n} does not unpack: {e}"));
                out
            })
            .collect()
    });
    Some(text[k].as_str())
}

/// The files of meshcat's browser viewer the server serves and the HTML inlines:
/// `(name, content type)`. Everything else in the folder is refused.
pub const VIEWER_FILES: &[(&str, &str)] = &[
    ("index.html", "text/html; charset=utf-8"),
    ("main.min.js", "text/javascript; charset=utf-8"),
    ("main.min.js.LICENSE.txt", "text/plain; charset=utf-8"),
    (
        "main.min.js.THIRD_PARTY_LICENSES.json",
        "application/json; charset=utf-8",
    ),
];

/// meshcat's browser files (`meshcat/viewer/dist` of the pinned wheel) and its licence.
#[derive(Debug, Clone)]
pub struct ViewerFiles {
    dir: PathBuf,
    licence: String,
}

impl ViewerFiles {
    /// The files in the project's venv (`$AMBIENT_VENV`, else [`ambient_venv`]'s cache
    /// rule).
    pub fn from_venv() -> Result<Self> {
        let venv = ambient_venv::venv_dir();
        let site = ambient_venv::site_packages(&venv).ok_or_else(|| ViewerError::ViewerFiles {
            path: venv.clone(),
            reason: "no Python venv with a site-packages folder here (create it with `cargo xtask venv`, or set AMBIENT_VENV)".into(),
        })?;
        Self::from_dir(&site.join("meshcat").join("viewer").join("dist"))
    }

    /// The files in `dir` (a `meshcat/viewer/dist` folder); its wheel's `LICENSE.txt`
    /// is looked for beside the package.
    pub fn from_dir(dir: &Path) -> Result<Self> {
        for (name, _) in VIEWER_FILES {
            if !dir.join(name).is_file() {
                return Err(ViewerError::ViewerFiles {
                    path: dir.to_path_buf(),
                    reason: format!("{name} is missing"),
                });
            }
        }
        let licence = licence_near(dir)
            .unwrap_or_else(|| "meshcat (MIT License, Copyright (c) 2017 Robin Deits)".to_string());
        Ok(Self {
            dir: dir.to_path_buf(),
            licence,
        })
    }

    /// The folder holding the files.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The bytes and content type of one of [`VIEWER_FILES`], or `None` for any other
    /// name (no path is ever joined from a request).
    pub fn read(&self, name: &str) -> Option<(Vec<u8>, &'static str)> {
        let (file, kind) = VIEWER_FILES.iter().find(|(n, _)| *n == name)?;
        std::fs::read(self.dir.join(file)).ok().map(|b| (b, *kind))
    }

    /// The viewer script's text.
    pub fn script(&self) -> Result<String> {
        let path = self.dir.join("main.min.js");
        std::fs::read_to_string(&path).map_err(|e| ViewerError::io(path, e))
    }

    /// The meshcat licence text and the bundled libraries' notices.
    pub fn licence(&self) -> String {
        let notices =
            std::fs::read_to_string(self.dir.join("main.min.js.LICENSE.txt")).unwrap_or_default();
        format!("{}\n\n{notices}", self.licence)
    }
}

/// `meshcat-*.dist-info/LICENSE.txt` (or `licenses/LICENSE.txt`) next to the package.
fn licence_near(dist: &Path) -> Option<String> {
    let site = dist.parent()?.parent()?.parent()?;
    for e in std::fs::read_dir(site).ok()?.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        if name.starts_with("meshcat-") && name.ends_with(".dist-info") {
            for candidate in ["LICENSE.txt", "licenses/LICENSE.txt"] {
                if let Ok(t) = std::fs::read_to_string(e.path().join(candidate)) {
                    return Some(t);
                }
            }
        }
    }
    None
}
