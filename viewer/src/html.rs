//! A self-contained HTML file: meshcat's viewer script inlined and the commands
//! embedded, so it opens offline from `file://` in any browser.

use std::path::Path;

use base64::Engine;

use crate::assets::ViewerFiles;
use crate::error::{Result, ViewerError};
use crate::protocol::Command;

/// The page: the viewer pane, meshcat's script, then every command fed in order to
/// `viewer.handle_command_bytearray` (base64 decoded synchronously, which keeps the order).
///
/// ```no_run
/// use ambient_viewer::{assets::ViewerFiles, html::html, Command};
/// let page = html(&[Command::delete("/meshcat")], &ViewerFiles::from_venv().unwrap(), "empty").unwrap();
/// assert!(page.contains("handle_command_bytearray"));
/// ```
pub fn html(commands: &[Command], files: &ViewerFiles, title: &str) -> Result<String> {
    let script = files.script()?.replace("</script", "<\\/script");
    let engine = base64::engine::general_purpose::STANDARD;
    let mut encoded = Vec::with_capacity(commands.len());
    for c in commands {
        encoded.push(format!("\"{}\"", engine.encode(c.encode()?)));
    }
    let licence = files.licence().replace("--", "- -");
    let title = title
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;");
    Ok(format!(
        r#"<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}</style>
</head>
<body>
<!-- Written by ambient view. The viewer below is meshcat's (meshcat-python 0.3.2,
     meshcat/viewer/dist/main.min.js):
{licence}
-->
<div id="meshcat-pane"></div>
<script>
{script}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var commands = [
{commands}
];
for (var i = 0; i < commands.length; i++) {{
  var text = atob(commands[i]);
  var bytes = new Uint8Array(text.length);
  for (var k = 0; k < text.length; k++) bytes[k] = text.charCodeAt(k);
  viewer.handle_command_bytearray(bytes);
}}
</script>
</body>
</html>
"#,
        commands = encoded.join(",\n"),
    ))
}

/// Writes [`html`] to `out` through a temporary file in the same folder, renamed into
/// place: a failed write leaves no partial file.
pub fn write_html(
    commands: &[Command],
    files: &ViewerFiles,
    title: &str,
    out: &Path,
) -> Result<()> {
    let page = html(commands, files, title)?;
    ambient_datasets::atomic::write_atomic(out, page.as_bytes())
        .map_err(|e| ViewerError::io(out, e))
}
