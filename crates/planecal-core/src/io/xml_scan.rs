//! A small XML element scanner: element names, attributes and byte spans, nothing else.
//!
//! The URDF reader ([`super::urdf_read`]) takes the links and joints from it, with the line of
//! every element for error messages, and the export finds the `<origin>` tags to rewrite while keeping every other byte of the file (comments, transmissions,
//! gazebo tags, meshes) untouched. It skips comments, CDATA, processing instructions and
//! declarations, and checks that tags nest properly.

/// One element of the document.
#[derive(Clone, Debug)]
pub(crate) struct Element {
    /// Tag name, with any namespace prefix (`xacro:macro`).
    pub name: String,
    /// Attributes in source order, values with the five predefined entities decoded.
    pub attrs: Vec<(String, String)>,
    /// Byte offset of the `<` of the start tag.
    pub start: usize,
    /// Byte offset just after the `>` of the start tag.
    pub open_end: usize,
    /// Byte offset just after the `>` of the end tag (`open_end` when self-closing).
    pub end: usize,
    /// Nesting depth (the root element is 0).
    pub depth: usize,
    /// Index of the parent element.
    pub parent: Option<usize>,
    /// Index of this element in the scan.
    pub index: usize,
}

impl Element {
    /// Value of attribute `name`.
    pub(crate) fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }
}

/// Scans `text` into its elements, in document order. Errors give a byte offset and a message.
pub(crate) fn scan(text: &str) -> Result<Vec<Element>, (usize, String)> {
    let mut out: Vec<Element> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    let mut i = 0;
    while let Some(k) = find(text, i, "<") {
        i = k;
        if let Some(end) = skip_markup(text, i)? {
            i = end;
            continue;
        }
        if text[i..].starts_with("</") {
            let close = find(text, i, ">").ok_or((i, "unterminated end tag".to_string()))?;
            let name = text[i + 2..close].trim();
            let Some(open) = stack.pop() else {
                return Err((i, format!("end tag </{name}> without a start tag")));
            };
            if out[open].name != name {
                return Err((i, format!("end tag </{name}> does not match <{}>", out[open].name)));
            }
            out[open].end = close + 1;
            i = close + 1;
            continue;
        }
        let tag = start_tag(text, i)?;
        let index = out.len();
        out.push(Element {
            name: tag.name,
            attrs: tag.attrs,
            start: i,
            open_end: tag.end,
            end: tag.end,
            depth: stack.len(),
            parent: stack.last().copied(),
            index,
        });
        if !tag.self_closing {
            stack.push(index);
        }
        i = tag.end;
    }
    if let Some(&open) = stack.last() {
        return Err((out[open].start, format!("element <{}> is never closed", out[open].name)));
    }
    Ok(out)
}

/// First offset of `pat` in `text` at or after `from`.
fn find(text: &str, from: usize, pat: &str) -> Option<usize> {
    text[from..].find(pat).map(|k| from + k)
}

/// The end of the comment, CDATA section, processing instruction or declaration at `i`, if
/// one starts there.
fn skip_markup(text: &str, i: usize) -> Result<Option<usize>, (usize, String)> {
    // DOCTYPE and other declarations last: their internal subsets are not supported.
    for (open, close, what) in [
        ("<!--", "-->", "comment"),
        ("<![CDATA[", "]]>", "CDATA section"),
        ("<?", "?>", "processing instruction"),
        ("<!", ">", "declaration"),
    ] {
        if text[i..].starts_with(open) {
            let end = find(text, i + open.len(), close).ok_or((i, format!("unterminated {what}")))?;
            return Ok(Some(end + close.len()));
        }
    }
    Ok(None)
}

/// A start tag: name, attributes, the offset after its `>` and whether it closes itself.
struct StartTag {
    name: String,
    attrs: Vec<(String, String)>,
    end: usize,
    self_closing: bool,
}

/// The start tag whose `<` is at `start`.
fn start_tag(text: &str, start: usize) -> Result<StartTag, (usize, String)> {
    let b = text.as_bytes();
    let skip_space = |mut j: usize| {
        while j < b.len() && b[j].is_ascii_whitespace() {
            j += 1;
        }
        j
    };
    let word_end = |mut j: usize, stop: &[u8]| {
        while j < b.len() && !b[j].is_ascii_whitespace() && !stop.contains(&b[j]) {
            j += 1;
        }
        j
    };
    let mut j = word_end(start + 1, b">/");
    let name = text[start + 1..j].to_string();
    if name.is_empty() {
        return Err((start, "empty tag name".into()));
    }
    let mut attrs = Vec::new();
    loop {
        j = skip_space(j);
        match b.get(j) {
            None => return Err((start, format!("unterminated start tag <{name}>"))),
            Some(b'>') => return Ok(StartTag { name, attrs, end: j + 1, self_closing: false }),
            Some(b'/') if b.get(j + 1) == Some(&b'>') => {
                return Ok(StartTag { name, attrs, end: j + 2, self_closing: true });
            }
            Some(b'/') => return Err((j, format!("stray '/' in start tag <{name}>"))),
            Some(_) => {}
        }
        let a0 = j;
        j = word_end(j, b"=>/");
        let key = text[a0..j].to_string();
        j = skip_space(j);
        if b.get(j) != Some(&b'=') {
            return Err((a0, format!("attribute `{key}` of <{name}> has no value")));
        }
        j = skip_space(j + 1);
        let q = match b.get(j) {
            Some(&q @ (b'"' | b'\'')) => q,
            _ => return Err((a0, format!("attribute `{key}` of <{name}> is not quoted"))),
        };
        let v0 = j + 1;
        let v1 = find(text, v0, if q == b'"' { "\"" } else { "'" })
            .ok_or((a0, format!("unterminated value of attribute `{key}`")))?;
        attrs.push((key, decode_entities(&text[v0..v1])));
        j = v1 + 1;
    }
}

fn decode_entities(s: &str) -> String {
    if !s.contains('&') {
        return s.to_string();
    }
    s.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"").replace("&apos;", "'").replace("&amp;", "&")
}

/// Escapes a string for use in a double-quoted attribute value.
pub(crate) fn escape_attr(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scans_nested_elements_and_skips_comments() {
        let t = "<?xml version=\"1.0\"?>\n<!-- <joint name=\"fake\"> -->\n<robot name='r &amp; s'>\n  <joint name=\"j\" type=\"fixed\"><origin xyz=\"1 2 3\"/></joint>\n  <link name=\"a\"/>\n</robot>\n";
        let e = scan(t).unwrap();
        let names: Vec<_> = e.iter().map(|x| x.name.as_str()).collect();
        assert_eq!(names, ["robot", "joint", "origin", "link"]);
        assert_eq!(e[0].attr("name"), Some("r & s"));
        assert_eq!(e[1].depth, 1);
        assert_eq!(e[2].parent, Some(1));
        assert_eq!(&t[e[2].start..e[2].end], "<origin xyz=\"1 2 3\"/>");
        assert!(t[e[1].start..e[1].end].ends_with("</joint>"));
    }

    #[test]
    fn rejects_malformed_xml() {
        assert!(scan("<robot><link></robot>").is_err());
        assert!(scan("<robot name=x/>").is_err());
        assert!(scan("<robot").is_err());
        assert!(scan("<robot><!-- x </robot>").is_err());
    }
}
