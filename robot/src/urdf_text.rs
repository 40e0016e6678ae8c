//! A cheap scan of URDF text before it reaches the XML parser: element nesting depth (a file
//! nested 30 000 levels deep overflowed the parser's stack), the root tag, and unexpanded xacro;
//! and, when the parser refuses the text, the attribute that explains why (its messages name no
//! line or element).

use crate::{Error, Result};

/// The deepest element nesting a URDF may have. Robot descriptions nest 4–6 levels
/// (`robot/link/visual/geometry/mesh`); 256 leaves room for any generator and keeps the XML
/// parser's recursion far from the stack's end.
pub const MAX_URDF_DEPTH: usize = 256;

/// One tag of the text: its byte offset, its element name, whether it closes or closes
/// itself, and its bytes from `<` to `>`.
struct Tag<'a> {
    pos: usize,
    name: String,
    closing: bool,
    self_closing: bool,
    bytes: &'a [u8],
}

/// The tags of `text` in order, skipping comments, CDATA, declarations and processing
/// instructions; an unterminated tag ends the scan (the parser names it).
fn tags(text: &str) -> impl Iterator<Item = Tag<'_>> {
    let b = text.as_bytes();
    let skip_to = move |from: usize, end: &[u8]| {
        b[from..]
            .windows(end.len())
            .position(|w| w == end)
            .map_or(b.len(), |k| from + k + end.len())
    };
    let mut i = 0;
    std::iter::from_fn(move || {
        loop {
            let p = i + b[i..].iter().position(|&c| c == b'<')?;
            let rest = &b[p..];
            let skipped = [
                (&b"<!--"[..], &b"-->"[..]),
                (b"<![CDATA[", b"]]>"),
                (b"<?", b"?>"),
                (b"<!", b">"),
            ]
            .into_iter()
            .find(|(open, _)| rest.starts_with(open));
            if let Some((open, close)) = skipped {
                i = skip_to(p + open.len(), close);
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
                i = b.len();
                return None;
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
            i = j + 1;
            return Some(Tag {
                pos: p,
                name: String::from_utf8_lossy(&name).into_owned(),
                closing,
                self_closing,
                bytes: tag,
            });
        }
    })
}

/// The line of byte `pos` in `text` (1-based).
fn line_at(text: &str, pos: usize) -> usize {
    1 + text.as_bytes()[..pos]
        .iter()
        .filter(|&&c| c == b'\n')
        .count()
}

/// Refuses text nested deeper than [`MAX_URDF_DEPTH`], whose first element is not `<robot>`,
/// or that holds xacro (`<xacro:…>` elements, `${…}` or `$(…)` in a tag).
///
/// # Errors
/// [`Error::UrdfTooDeep`]; [`Error::Urdf`] naming the line for another root tag or xacro.
pub(crate) fn check_plain_urdf(text: &str, origin: &str) -> Result<()> {
    let err = |pos: usize, message: String| Error::Urdf {
        origin: origin.to_owned(),
        message: format!("line {}: {message}", line_at(text, pos)),
    };
    let (mut depth, mut seen_root) = (0usize, false);
    for tag in tags(text) {
        let (p, name) = (tag.pos, &tag.name);
        if name.starts_with("xacro:") || tag.bytes.windows(2).any(|w| w == b"${" || w == b"$(") {
            return Err(err(
                p,
                format!(
                    "`{}` is unexpanded xacro; expand it first (`xacro model.urdf.xacro > \
                     model.urdf`)",
                    String::from_utf8_lossy(&tag.bytes[..tag.bytes.len().min(60)])
                ),
            ));
        }
        if tag.closing {
            depth = depth.saturating_sub(1);
            continue;
        }
        if !seen_root {
            seen_root = true;
            if name != "robot" {
                return Err(err(
                    p,
                    format!("the root element is <{name}>; a URDF's is <robot>"),
                ));
            }
        }
        if !tag.self_closing {
            depth += 1;
            if depth > MAX_URDF_DEPTH {
                return Err(Error::UrdfTooDeep {
                    origin: origin.to_owned(),
                    line: line_at(text, p),
                    limit: MAX_URDF_DEPTH,
                });
            }
        }
    }
    Ok(())
}

/// The attributes of a tag, `(name, value)`, values unquoted (entities left as written).
fn attributes(tag: &[u8]) -> Vec<(String, String)> {
    let text = String::from_utf8_lossy(tag);
    let body = text
        .trim_start_matches('<')
        .trim_end_matches('>')
        .trim_end_matches('/');
    let mut out = Vec::new();
    let mut rest = body.trim_start_matches(|c: char| !c.is_whitespace());
    while let Some(eq) = rest.find('=') {
        let name = rest[..eq].trim().to_owned();
        let after = rest[eq + 1..].trim_start();
        let Some(q) = after.chars().next().filter(|c| *c == '"' || *c == '\'') else {
            break;
        };
        let Some(close) = after[1..].find(q) else {
            break;
        };
        out.push((name, after[1..=close].to_owned()));
        rest = &after[close + 2..];
    }
    out
}

/// Which attributes of which URDF elements the parser reads as numbers (`1`) or as vectors
/// of `n` numbers, and which it requires.
const NUMBERS: [(&str, &[&str], usize); 12] = [
    ("mass", &["value"], 1),
    ("inertia", &["ixx", "ixy", "ixz", "iyy", "iyz", "izz"], 1),
    ("limit", &["lower", "upper", "effort", "velocity"], 1),
    ("dynamics", &["damping", "friction"], 1),
    ("origin", &["xyz", "rpy"], 3),
    ("axis", &["xyz"], 3),
    ("box", &["size"], 3),
    ("cylinder", &["radius", "length"], 1),
    ("sphere", &["radius"], 1),
    ("mesh", &["scale"], 3),
    ("color", &["rgba"], 4),
    ("mimic", &["multiplier", "offset"], 1),
];

/// The attributes the parser requires, per element.
const REQUIRED: [(&str, &[&str]); 13] = [
    ("link", &["name"]),
    ("joint", &["name", "type"]),
    ("parent", &["link"]),
    ("child", &["link"]),
    ("mass", &["value"]),
    ("inertia", &["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]),
    ("limit", &["velocity"]),
    ("axis", &["xyz"]),
    ("box", &["size"]),
    ("cylinder", &["radius", "length"]),
    ("sphere", &["radius"]),
    ("mesh", &["filename"]),
    ("color", &["rgba"]),
];

/// The joint types the parser knows.
const JOINT_TYPES: [&str; 7] = [
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "spherical",
];

/// Where in `text` the URDF parser's complaint lies, in words a URDF's author reads: the line,
/// the element, the attribute, its value and what was expected. `None` when no attribute
/// explains it (the parser's own message is then shown).
pub(crate) fn diagnose(text: &str) -> Option<String> {
    for tag in tags(text).filter(|t| !t.closing) {
        let attrs = attributes(tag.bytes);
        let get = |a: &str| attrs.iter().find(|(n, _)| n == a).map(|(_, v)| v.as_str());
        let at = |m: String| format!("line {}: <{}> {m}", line_at(text, tag.pos), tag.name);
        if let Some((_, required)) = REQUIRED.iter().find(|(e, _)| *e == tag.name)
            && let Some(missing) = required.iter().find(|a| get(a).is_none())
        {
            return Some(at(format!("has no `{missing}` attribute; expected one")));
        }
        if tag.name == "joint"
            && let Some(ty) = get("type")
            && !JOINT_TYPES.contains(&ty)
        {
            return Some(at(format!(
                "attribute `type` is `{ty}`; expected one of {}",
                JOINT_TYPES.join(", ")
            )));
        }
        let Some((_, names, n)) = NUMBERS.iter().find(|(e, _, _)| *e == tag.name) else {
            continue;
        };
        for a in *names {
            let Some(v) = get(a).filter(|v| !v.contains('&')) else {
                continue;
            };
            let parts: Vec<&str> = v.split_whitespace().collect();
            let numeric = parts.iter().all(|p| p.parse::<f64>().is_ok());
            if !numeric || parts.len() != *n {
                let want = if *n == 1 {
                    "a number".to_owned()
                } else {
                    format!("{n} numbers separated by spaces")
                };
                return Some(at(format!("attribute `{a}` is `{v}`; expected {want}")));
            }
        }
    }
    None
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

    #[test]
    fn the_attribute_behind_a_parse_error_is_named_with_its_line() {
        let arm = |inner: &str| {
            format!("<robot name=\"r\">\n<link name=\"a\">\n{inner}\n</link>\n</robot>")
        };
        let cases = [
            (
                "<inertial><mass value=\"abc\"/></inertial>",
                "line 3: <mass> attribute `value` is `abc`; expected a number",
            ),
            (
                "<visual><origin xyz=\"0 0\"/></visual>",
                "line 3: <origin> attribute `xyz` is `0 0`; expected 3 numbers separated by spaces",
            ),
            (
                "<inertial><mass valu=\"1\"/></inertial>",
                "line 3: <mass> has no `value` attribute",
            ),
        ];
        for (inner, want) in cases {
            let got = diagnose(&arm(inner)).unwrap_or_default();
            assert!(
                got.starts_with(want),
                "{want:?} is not the start of {got:?}"
            );
        }
        let joint = "<robot name=\"r\"><joint name=\"j\" type=\"revolut\"/></robot>";
        assert!(
            diagnose(joint)
                .unwrap()
                .contains("`type` is `revolut`; expected one of")
        );
        assert_eq!(diagnose(&arm("<visual/>")), None);
        assert_eq!(
            attributes(b"<a x=\"1 2\" y='b'/>"),
            [
                ("x".to_owned(), "1 2".to_owned()),
                ("y".to_owned(), "b".to_owned())
            ]
        );
    }
}
