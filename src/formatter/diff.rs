//! A unified line diff, for `opq fmt --check`.
//!
//! Formatting changes lines in place, so after the common head and tail are cut off the
//! middle is small; it is diffed by longest common subsequence when that table is
//! small enough (bounded, not sized by the input), else shown as removed then added.

const MAX_TABLE: usize = 4_000_000;
const CONTEXT: usize = 3;

#[derive(Clone, Copy, PartialEq, Eq)]
enum Op {
    Same,
    Del,
    Add,
}

/// The edit script from `a` to `b`: each step with its line.
fn script<'a>(a: &[&'a str], b: &[&'a str]) -> Vec<(Op, &'a str)> {
    let head = a.iter().zip(b).take_while(|(x, y)| x == y).count();
    let tail = a[head..].iter().rev().zip(b[head..].iter().rev()).take_while(|(x, y)| x == y).count();
    let (ma, mb) = (&a[head..a.len() - tail], &b[head..b.len() - tail]);
    let mut out: Vec<(Op, &str)> = a[..head].iter().map(|l| (Op::Same, *l)).collect();
    let (n, m) = (ma.len(), mb.len());
    if (n + 1).saturating_mul(m + 1) <= MAX_TABLE {
        // lcs[i][j]: the longest common subsequence of ma[i..] and mb[j..].
        let w = m + 1;
        let mut lcs = vec![0u32; (n + 1) * w];
        for i in (0..n).rev() {
            for j in (0..m).rev() {
                lcs[i * w + j] = if ma[i] == mb[j] {
                    lcs[(i + 1) * w + j + 1] + 1
                } else {
                    lcs[(i + 1) * w + j].max(lcs[i * w + j + 1])
                };
            }
        }
        let (mut i, mut j) = (0, 0);
        while i < n || j < m {
            if i < n && j < m && ma[i] == mb[j] {
                out.push((Op::Same, ma[i]));
                i += 1;
                j += 1;
            } else if i < n && (j == m || lcs[(i + 1) * w + j] >= lcs[i * w + j + 1]) {
                out.push((Op::Del, ma[i]));
                i += 1;
            } else {
                out.push((Op::Add, mb[j]));
                j += 1;
            }
        }
    } else {
        out.extend(ma.iter().map(|l| (Op::Del, *l)));
        out.extend(mb.iter().map(|l| (Op::Add, *l)));
    }
    out.extend(a[a.len() - tail..].iter().map(|l| (Op::Same, *l)));
    out
}

/// `diff -u`-style text from `old` to `new` (empty when they are equal).
pub fn unified(name: &str, old: &str, new: &str) -> String {
    let a: Vec<&str> = old.lines().collect();
    let b: Vec<&str> = new.lines().collect();
    let s = script(&a, &b);
    let changed: Vec<usize> = (0..s.len()).filter(|&k| s[k].0 != Op::Same).collect();
    if changed.is_empty() {
        return if old == new {
            String::new()
        } else {
            format!("--- {name}\n+++ {name} (formatted)\n (line endings differ)\n")
        };
    }
    let mut out = format!("--- {name}\n+++ {name} (formatted)\n");
    // Line numbers before each step, in `a` and in `b`.
    let mut at = Vec::with_capacity(s.len() + 1);
    let (mut la, mut lb) = (0, 0);
    for (op, _) in &s {
        at.push((la, lb));
        match op {
            Op::Same => (la, lb) = (la + 1, lb + 1),
            Op::Del => la += 1,
            Op::Add => lb += 1,
        }
    }
    at.push((la, lb));
    let mut k = 0;
    while k < changed.len() {
        let start = changed[k].saturating_sub(CONTEXT);
        let mut last = changed[k];
        while k + 1 < changed.len() && changed[k + 1] <= last + 2 * CONTEXT + 1 {
            k += 1;
            last = changed[k];
        }
        let end = (last + CONTEXT + 1).min(s.len());
        let (a0, b0) = at[start];
        let (a1, b1) = at[end];
        out.push_str(&format!("@@ -{},{} +{},{} @@\n", a0 + 1, a1 - a0, b0 + 1, b1 - b0));
        for (op, line) in &s[start..end] {
            let mark = match op {
                Op::Same => ' ',
                Op::Del => '-',
                Op::Add => '+',
            };
            out.push(mark);
            out.push_str(line);
            out.push('\n');
        }
        k += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_changed_line_with_its_context() {
        let old = "a\nb\nc\nd\ne\nf\ng\nh\n";
        let new = "a\nb\nc\nd\nE\nf\ng\nh\n";
        assert_eq!(
            super::unified("x", old, new),
            "--- x\n+++ x (formatted)\n@@ -2,7 +2,7 @@\n b\n c\n d\n-e\n+E\n f\n g\n h\n"
        );
        assert_eq!(super::unified("x", old, old), "");
    }
}
