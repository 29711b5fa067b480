//! SVG figures parsed as XML for the tests (tests/plot.rs, tests/cli.rs): elements in document
//! order with their attributes and text.

use std::collections::BTreeMap;

use quick_xml::events::Event;

/// One element of an SVG: its name, attributes and text.
#[derive(Debug, Clone)]
pub struct Element {
    pub name: String,
    pub attrs: BTreeMap<String, String>,
    pub text: String,
}

impl Element {
    pub fn attr(&self, k: &str) -> &str {
        self.attrs.get(k).map_or("", |s| s.as_str())
    }
    /// The `points` of a polyline or polygon.
    pub fn points(&self) -> Vec<(i32, i32)> {
        self.attr("points")
            .split_whitespace()
            .map(|p| {
                let (x, y) = p.split_once(',').expect("x,y");
                (x.parse().expect("x"), y.parse().expect("y"))
            })
            .collect()
    }
    pub fn num(&self, k: &str) -> i32 {
        self.attr(k)
            .parse()
            .unwrap_or_else(|_| panic!("{k} of {self:?}"))
    }
}

/// Parses an SVG as XML (failing on malformed XML) into its elements, in document order.
pub fn parse(svg: &str) -> Vec<Element> {
    let mut reader = quick_xml::Reader::from_str(svg);
    let mut out: Vec<Element> = Vec::new();
    let mut open: Vec<usize> = Vec::new();
    loop {
        match reader.read_event().expect("well-formed XML") {
            Event::Start(e) => {
                out.push(element(&e));
                open.push(out.len() - 1);
            }
            Event::Empty(e) => out.push(element(&e)),
            Event::End(_) => {
                open.pop();
            }
            Event::Text(t) => {
                if let Some(&i) = open.last() {
                    out[i].text.push_str(&t.xml_content().expect("utf-8"));
                }
            }
            Event::GeneralRef(r) => {
                if let Some(&i) = open.last() {
                    let name = r.decode().expect("utf-8");
                    out[i].text.push_str(match name.as_ref() {
                        "lt" => "<",
                        "gt" => ">",
                        "amp" => "&",
                        "quot" => "\"",
                        "apos" => "'",
                        other => panic!("unknown entity {other}"),
                    });
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    assert!(open.is_empty(), "unclosed elements");
    for e in &mut out {
        e.text = e.text.trim().to_string();
    }
    out
}

fn element(e: &quick_xml::events::BytesStart<'_>) -> Element {
    let name = String::from_utf8(e.name().as_ref().to_vec()).expect("utf-8");
    let attrs = e
        .attributes()
        .map(|a| {
            let a = a.expect("attribute");
            let k = String::from_utf8(a.key.as_ref().to_vec()).expect("utf-8");
            (k, a.unescape_value().expect("value").into_owned())
        })
        .collect();
    Element {
        name,
        attrs,
        text: String::new(),
    }
}
