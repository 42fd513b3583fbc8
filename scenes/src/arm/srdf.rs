//! The part of an SRDF (MoveIt's semantic robot description) the collision model needs:
//! the `<disable_collisions link1=".." link2=".."/>` pairs.

use std::path::Path;

use crate::error::SceneError;

/// The disabled self-collision link pairs of an SRDF document, in document order.
///
/// ```
/// let pairs = ambient_scenes::arm::srdf::disabled_collisions(
///     r#"<robot name="r"><disable_collisions link1="a" link2="b" reason="Adjacent"/></robot>"#,
///     "r.srdf".as_ref(),
/// )?;
/// assert_eq!(pairs, vec![("a".to_string(), "b".to_string())]);
/// # Ok::<(), ambient_scenes::SceneError>(())
/// ```
pub fn disabled_collisions(text: &str, path: &Path) -> Result<Vec<(String, String)>, SceneError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| SceneError::Parse {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(SceneError::Invalid {
            path: path.to_path_buf(),
            field: "root element".into(),
            value: format!("<{}>", root.tag_name().name()),
            reason: "an SRDF's root element is <robot>".into(),
        });
    }
    let mut pairs = Vec::new();
    for (k, node) in root
        .children()
        .filter(|n| n.has_tag_name("disable_collisions"))
        .enumerate()
    {
        let attr = |name: &str| {
            node.attribute(name)
                .map(str::to_string)
                .ok_or_else(|| SceneError::Invalid {
                    path: path.to_path_buf(),
                    field: format!("disable_collisions[{k}].{name}"),
                    value: "(missing)".into(),
                    reason: format!(
                        "line {}: every <disable_collisions> names link1 and link2",
                        doc.text_pos_at(node.range().start).row
                    ),
                })
        };
        pairs.push((attr("link1")?, attr("link2")?));
    }
    Ok(pairs)
}
