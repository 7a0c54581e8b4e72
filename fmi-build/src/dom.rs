//! The source XML as a tree: elements with their attributes in document order, children, and
//! the byte span of their content in the source (so that vendor annotations can be carried
//! over verbatim). Comments, processing instructions and whitespace are not kept.

use quick_xml::events::Event;
use quick_xml::Reader;

#[derive(Clone, Debug, Default)]
pub struct Element {
    pub name: String,
    pub attrs: Vec<(String, String)>,
    pub children: Vec<Element>,
    /// Byte range of the content between the start and the end tag (empty for `<x/>`).
    pub inner: std::ops::Range<usize>,
    /// Byte range of the element, tags included.
    pub outer: std::ops::Range<usize>,
}

impl Element {
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
    pub fn child(&self, name: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == name)
    }
    pub fn children_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Element> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }
}

/// Parses `xml` into its root element.
pub fn parse(xml: &str) -> Result<Element, String> {
    let mut reader = Reader::from_str(xml);
    let mut stack: Vec<Element> = vec![Element::default()];
    loop {
        let before = reader.buffer_position() as usize;
        let ev = reader
            .read_event()
            .map_err(|e| format!("XML error at {}: {e}", reader.buffer_position()))?;
        let after = reader.buffer_position() as usize;
        let (e, empty) = match &ev {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(_) => {
                let mut el = stack.pop().ok_or("unbalanced end tag")?;
                el.inner.end = before;
                el.outer.end = after;
                stack
                    .last_mut()
                    .ok_or("unbalanced end tag")?
                    .children
                    .push(el);
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let mut el = Element {
            name: e.name().into_inner().to_string(),
            ..Default::default()
        };
        for a in e.attributes() {
            let a = a.map_err(|err| format!("bad attribute: {err}"))?;
            let key = a.key.into_inner().to_string();
            let value = a
                .normalized_value(quick_xml::XmlVersion::Implicit1_0)
                .map_err(|err| format!("bad attribute value of {key}: {err}"))?;
            el.attrs.push((key, value.into_owned()));
        }
        el.inner = after..after;
        el.outer = before..after;
        if empty {
            stack.last_mut().expect("root").children.push(el);
        } else {
            stack.push(el);
        }
    }
    let mut doc = stack
        .pop()
        .filter(|_| stack.is_empty())
        .ok_or("unclosed element")?;
    if doc.children.len() != 1 {
        return Err("the document must have one root element".into());
    }
    Ok(doc.children.remove(0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elements_attributes_and_inner_spans() {
        let xml = r#"<?xml version="1.0"?><a x="1" y="&quot;q&quot;"><!-- c --><b/><c z="2">  <d/>text</c></a>"#;
        let a = parse(xml).unwrap();
        assert_eq!((a.name.as_str(), a.attr("y")), ("a", Some("\"q\"")));
        assert_eq!(
            a.children
                .iter()
                .map(|c| c.name.as_str())
                .collect::<Vec<_>>(),
            ["b", "c"]
        );
        let c = a.child("c").unwrap();
        assert_eq!(&xml[c.inner.clone()], "  <d/>text");
        assert!(a.child("b").unwrap().inner.is_empty());
        assert!(parse("<a><b></a>").is_err());
    }
}
