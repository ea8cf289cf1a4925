//! Aligned plain-text tables: the first column left-aligned, the rest right-aligned.

pub struct Table {
    rows: Vec<Vec<String>>,
    header_rows: usize,
}

impl Table {
    pub fn new(headers: Vec<Vec<String>>) -> Table {
        let header_rows = headers.len();
        Table {
            rows: headers,
            header_rows,
        }
    }

    pub fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }

    pub fn render(&self, indent: &str) -> String {
        let cols = self.rows.iter().map(|r| r.len()).max().unwrap_or(0);
        let mut widths = vec![0usize; cols];
        for r in &self.rows {
            for (i, c) in r.iter().enumerate() {
                widths[i] = widths[i].max(c.chars().count());
            }
        }
        let mut out = String::new();
        for (ri, r) in self.rows.iter().enumerate() {
            let mut line = String::from(indent);
            for (i, w) in widths.iter().enumerate() {
                let c = r.get(i).map(|s| s.as_str()).unwrap_or("");
                let pad = w - c.chars().count();
                if i == 0 {
                    line.push_str(c);
                    line.push_str(&" ".repeat(pad));
                } else {
                    line.push_str("  ");
                    line.push_str(&" ".repeat(pad));
                    line.push_str(c);
                }
            }
            out.push_str(line.trim_end());
            out.push('\n');
            if ri + 1 == self.header_rows && self.header_rows > 0 {
                let total: usize =
                    widths.iter().sum::<usize>() + 2 * widths.len().saturating_sub(1);
                out.push_str(indent);
                out.push_str(&"-".repeat(total));
                out.push('\n');
            }
        }
        out
    }
}
