//! Mutations of a fuzz input, shared by the fuzz suites: each names where it acts as a fraction
//! of the input's length, so that a shrunk case stays meaningful as the input changes.

/// One edit of an input.
#[derive(Debug, Clone)]
pub enum Mutation {
    /// Remove up to `len` bytes.
    Delete { at: f64, len: usize },
    /// Insert text (tokens of the format).
    Insert { at: f64, text: String },
    /// Copy up to `len` bytes from `at` to `to`.
    Duplicate { at: f64, len: usize, to: f64 },
    /// Insert raw bytes.
    Bytes { at: f64, bytes: Vec<u8> },
    /// Overwrite bytes in place (as many as fit).
    Overwrite { at: f64, bytes: Vec<u8> },
}

/// Applies `muts` to `b` in order.
pub fn apply(b: &mut Vec<u8>, muts: &[Mutation]) {
    let pos = |b: &Vec<u8>, f: f64| ((b.len() as f64) * f) as usize;
    for m in muts {
        match m {
            Mutation::Delete { at, len } => {
                let i = pos(b, *at);
                let j = (i + len).min(b.len());
                b.drain(i..j);
            }
            Mutation::Insert { at, text } => {
                let i = pos(b, *at);
                b.splice(i..i, text.bytes());
            }
            Mutation::Duplicate { at, len, to } => {
                let i = pos(b, *at);
                let j = (i + len).min(b.len());
                let piece = b[i..j].to_vec();
                let k = pos(b, *to);
                b.splice(k..k, piece);
            }
            Mutation::Bytes { at, bytes } => {
                let i = pos(b, *at);
                b.splice(i..i, bytes.iter().copied());
            }
            Mutation::Overwrite { at, bytes } => {
                let i = pos(b, *at);
                let j = (i + bytes.len()).min(b.len());
                b.splice(i..j, bytes[..j - i].iter().copied());
            }
        }
    }
}
