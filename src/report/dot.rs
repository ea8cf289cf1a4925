//! `vib graph`: the equation graph as Graphviz DOT. Coordinates are nodes (boxes for
//! translations, ellipses for rotations), `ground` one node, each element an edge.

use crate::model::{CoordKind, Model};
use std::fmt::Write;

fn quote(s: &str) -> String {
    format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
}

pub fn render(model: &Model, title: Option<&str>) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "graph vib {{");
    if let Some(t) = title {
        let _ = writeln!(s, "  label={};", quote(t));
    }
    let _ = writeln!(s, "  ground [shape=plaintext];");
    for c in &model.coordinates {
        let shape = match c.kind {
            CoordKind::Translation => "box",
            CoordKind::Rotation => "ellipse",
        };
        let style = if c.massless { ", style=dashed" } else { "" };
        let _ = writeln!(s, "  {} [shape={shape}{style}];", quote(&c.name));
    }
    for e in &model.edges {
        let name = |ids: &[crate::model::CoordId]| -> Vec<String> {
            if ids.is_empty() {
                vec!["ground".to_string()]
            } else {
                ids.iter()
                    .map(|c| model.coordinates[c.index()].name.clone())
                    .collect()
            }
        };
        if e.kind == "beam_spring" {
            // The beam is drawn as its own node, held by its supports, carrying its points.
            let _ = writeln!(s, "  {} [shape=note];", quote(&e.label));
            let _ = writeln!(
                s,
                "  \"ground\" -- {} [label=\"supports\"];",
                quote(&e.label)
            );
            for b in name(&e.to) {
                let _ = writeln!(s, "  {} -- {};", quote(&e.label), quote(&b));
            }
            continue;
        }
        let from = name(&e.from);
        let to = name(&e.to);
        let label = if e.label.is_empty() {
            e.element.clone()
        } else {
            e.label.clone()
        };
        let style = match e.kind.as_str() {
            "damper" => " style=dashed",
            "constraint" | "pin" | "cable" | "gear" => " style=dotted",
            "force" | "moment" => " style=bold",
            _ => "",
        };
        for a in &from {
            for b in &to {
                if a != b || from.len() == 1 {
                    let _ = writeln!(
                        s,
                        "  {} -- {} [label={}{style}];",
                        quote(a),
                        quote(b),
                        quote(&label)
                    );
                }
            }
        }
    }
    let _ = writeln!(s, "}}");
    s
}
