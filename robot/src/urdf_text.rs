//! A cheap scan of URDF text before it reaches the XML parser: element nesting depth (a file
//! nested 30 000 levels deep overflowed the parser's stack), the root tag, and unexpanded xacro.

use crate::{Error, Result};

/// The deepest element nesting a URDF may have. Robot descriptions nest 4–6 levels
/// (`robot/link/visual/geometry/mesh`); 256 leaves room for any generator and keeps the XML
/// parser's recursion far from the stack's end.
pub const MAX_URDF_DEPTH: usize = 256;

/// Refuses text nested deeper than [`MAX_URDF_DEPTH`], whose first element is not `<robot>`,
/// or that holds xacro (`<xacro:…>` elements, `${…}` or `$(…)` in a tag).
///
/// # Errors
/// [`Error::UrdfTooDeep`]; [`Error::Urdf`] naming the line for another root tag or xacro.
pub(crate) fn check_plain_urdf(text: &str, origin: &str) -> Result<()> {
    let b = text.as_bytes();
    let line_at = |pos: usize| 1 + b[..pos].iter().filter(|&&c| c == b'\n').count();
    let err = |pos: usize, message: String| Error::Urdf {
        origin: origin.to_owned(),
        message: format!("line {}: {message}", line_at(pos)),
    };
    let skip_to = |from: usize, end: &[u8]| {
        b[from..]
            .windows(end.len())
            .position(|w| w == end)
            .map_or(b.len(), |k| from + k + end.len())
    };
    let (mut i, mut depth, mut seen_root) = (0, 0usize, false);
    while let Some(k) = b[i..].iter().position(|&c| c == b'<') {
        let p = i + k;
        let rest = &b[p..];
        if rest.starts_with(b"<!--") {
            i = skip_to(p + 4, b"-->");
            continue;
        }
        if rest.starts_with(b"<![CDATA[") {
            i = skip_to(p + 9, b"]]>");
            continue;
        }
        if rest.starts_with(b"<?") {
            i = skip_to(p + 2, b"?>");
            continue;
        }
        if rest.starts_with(b"<!") {
            i = skip_to(p + 2, b">");
            continue;
        }
        // The tag's end: the first `>` outside a quoted attribute value.
        let mut j = p + 1;
        let mut quote = None;
        while j < b.len() {
            let c = b[j];
            match quote {
                Some(q) if c == q => quote = None,
                Some(_) => {}
                None if c == b'"' || c == b'\'' => quote = Some(c),
                None if c == b'>' => break,
                None => {}
            }
            j += 1;
        }
        if j >= b.len() {
            // An unterminated tag: the parser names it.
            break;
        }
        let tag = &b[p..=j];
        let closing = tag.get(1) == Some(&b'/');
        let self_closing = tag.len() >= 2 && tag[tag.len() - 2] == b'/';
        let name_start = if closing { 2 } else { 1 };
        let name: Vec<u8> = tag[name_start.min(tag.len())..]
            .iter()
            .take_while(|c| !(c.is_ascii_whitespace() || **c == b'/' || **c == b'>'))
            .copied()
            .collect();
        let name = String::from_utf8_lossy(&name);
        if name.starts_with("xacro:") || tag.windows(2).any(|w| w == b"${" || w == b"$(") {
            return Err(err(
                p,
                format!(
                    "`{}` is unexpanded xacro; expand it first (`xacro model.urdf.xacro > \
                     model.urdf`)",
                    String::from_utf8_lossy(&tag[..tag.len().min(60)])
                ),
            ));
        }
        if closing {
            depth = depth.saturating_sub(1);
        } else {
            if !seen_root {
                seen_root = true;
                if name != "robot" {
                    return Err(err(
                        p,
                        format!("the root element is <{name}>; a URDF's is <robot>"),
                    ));
                }
            }
            if !self_closing {
                depth += 1;
                if depth > MAX_URDF_DEPTH {
                    return Err(Error::UrdfTooDeep {
                        origin: origin.to_owned(),
                        line: line_at(p),
                        limit: MAX_URDF_DEPTH,
                    });
                }
            }
        }
        i = j + 1;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_urdf_with_comments_and_a_declaration_passes() {
        let text = "<?xml version=\"1.0\"?>\n<!-- <xacro:nope> ${x} -->\n<robot name=\"r\">\
                    <link name=\"a>b\"/><link name=\"c\"><visual/></link></robot>";
        check_plain_urdf(text, "t").unwrap();
    }

    #[test]
    fn depth_root_and_xacro_are_refused_with_the_line() {
        let deep = format!(
            "<robot>\n{}{}</robot>",
            "<a>".repeat(MAX_URDF_DEPTH),
            "</a>".repeat(MAX_URDF_DEPTH)
        );
        let e = check_plain_urdf(&deep, "t").unwrap_err();
        assert!(
            matches!(
                e,
                Error::UrdfTooDeep {
                    line: 2,
                    limit: MAX_URDF_DEPTH,
                    ..
                }
            ),
            "{e:?}"
        );
        let ok = format!(
            "<robot>{}{}</robot>",
            "<a>".repeat(MAX_URDF_DEPTH - 1),
            "</a>".repeat(MAX_URDF_DEPTH - 1)
        );
        check_plain_urdf(&ok, "t").unwrap();
        let e = check_plain_urdf("<sdf version=\"1.6\"><model/></sdf>", "t").unwrap_err();
        assert!(e.to_string().contains("<sdf>"), "{e}");
        let e = check_plain_urdf("<robot>\n<xacro:macro name=\"m\"/></robot>", "t").unwrap_err();
        assert!(
            e.to_string().contains("line 2") && e.to_string().contains("xacro"),
            "{e}"
        );
        let e = check_plain_urdf("<robot><link name=\"${prefix}a\"/></robot>", "t").unwrap_err();
        assert!(e.to_string().contains("xacro"), "{e}");
    }
}
