//! Why a pool, model or invention checkpoint cannot be read: one error type for the three
//! formats of [`crate::manifest`], each variant naming the file and, where it applies, the
//! field. Loading never panics on a file; it returns one of these.

use crate::tensors::WeightsError;

/// Which kind of file an error is about (for messages).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Artifact {
    /// A pool (`pool.json`, or the `pool` of a model).
    Pool,
    /// A model directory's `model.json`.
    Model,
    /// An invention checkpoint's group file.
    Checkpoint,
    /// A baseline policy's `policy.json`.
    Policy,
}

impl Artifact {
    fn noun(self) -> &'static str {
        match self {
            Artifact::Pool => "pool",
            Artifact::Model => "model",
            Artifact::Checkpoint => "checkpoint",
            Artifact::Policy => "policy",
        }
    }

    /// What to do about a file of another spec or an older schema.
    fn remedy(self) -> &'static str {
        match self {
            Artifact::Pool => "invent it again with `ivntr invent`",
            Artifact::Model => "learn it again with `ivntr learn`",
            Artifact::Checkpoint => "the run starts the group over",
            Artifact::Policy => "train it again with `ivntr baseline`",
        }
    }
}

impl std::fmt::Display for Artifact {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.noun())
    }
}

/// Why a pool, model or checkpoint file cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    /// The file is not JSON.
    #[error("{file} is not valid JSON: {source}")]
    Json {
        /// The file.
        file: String,
        /// The parser's error (with line and column).
        source: serde_json::Error,
    },
    /// JSON, but not of the schema's shape: a missing field, a value of the wrong type.
    #[error("{file}: `{path}`: {source}")]
    Shape {
        /// The file.
        file: String,
        /// Where in the file (`pool.bases[0].hidden`).
        path: String,
        /// What is wrong there.
        source: serde_json::Error,
    },
    /// Not a file of this schema at all.
    #[error("{file}: not an `{expected}` {artifact}")]
    Schema {
        /// The file.
        file: String,
        /// The schema tag this ivntr reads.
        expected: &'static str,
        /// What kind of file.
        artifact: Artifact,
    },
    /// An earlier version of the schema.
    #[error(
        "{file}: an `{found}` {artifact}, from an older ivntr; this one reads `{expected}`: {}",
        artifact.remedy()
    )]
    OlderSchema {
        /// The file.
        file: String,
        /// The tag the file carries.
        found: String,
        /// The tag this ivntr reads.
        expected: &'static str,
        /// What kind of file.
        artifact: Artifact,
    },
    /// Made from another spec (its recorded hash is not the given spec's).
    #[error(
        "this {artifact} was made from a different spec ({file} records {recorded}, the spec given hashes to {expected}); {}",
        artifact.remedy()
    )]
    OtherSpec {
        /// The file.
        file: String,
        /// The hash the file records (or `no hash`).
        recorded: String,
        /// The given spec's hash.
        expected: String,
        /// What kind of file.
        artifact: Artifact,
    },
    /// A well-formed field whose value does not fit the spec or the rest of the file.
    #[error("{file}: {what}: {message}")]
    Invalid {
        /// The file.
        file: String,
        /// The entry (`operator 3`, `base B2`).
        what: String,
        /// What is wrong with it.
        message: String,
    },
    /// The weights file.
    #[error(transparent)]
    Weights(#[from] WeightsError),
}

/// An entry of a file, for [`FormatError::Invalid`] messages.
pub(crate) struct Entry<'a> {
    file: &'a str,
    what: String,
}

impl<'a> Entry<'a> {
    /// Entry `what` of `file`.
    pub(crate) fn new(file: &'a str, what: impl Into<String>) -> Self {
        Entry {
            file,
            what: what.into(),
        }
    }

    /// The error `message` about this entry.
    pub(crate) fn err(&self, message: impl std::fmt::Display) -> FormatError {
        FormatError::Invalid {
            file: self.file.to_string(),
            what: self.what.clone(),
            message: message.to_string(),
        }
    }
}

/// Parses `text` of `file` as `T`, after checking its `schema` tag and, when given, its
/// recorded spec hash: a file of another schema or spec is named as such before its shape is
/// looked at (an older model is not "missing a field", it is older).
pub(crate) fn parse<T: serde::de::DeserializeOwned>(
    text: &str,
    file: &str,
    artifact: Artifact,
    schema: &'static str,
    spec_hash: Option<&str>,
) -> Result<T, FormatError> {
    /// The two fields checked first; every other is ignored here.
    #[derive(serde::Deserialize)]
    struct Header {
        schema: Option<serde_json::Value>,
        spec_hash: Option<serde_json::Value>,
    }
    let header: Header = serde_json::from_str(text).map_err(|source| FormatError::Json {
        file: file.to_string(),
        source,
    })?;
    let prefix = schema.split('/').next().unwrap_or(schema);
    match header.schema.as_ref().and_then(|s| s.as_str()) {
        Some(s) if s == schema => {}
        Some(s) if s.starts_with(&format!("{prefix}/")) => {
            return Err(FormatError::OlderSchema {
                file: file.to_string(),
                found: s.to_string(),
                expected: schema,
                artifact,
            });
        }
        _ => {
            return Err(FormatError::Schema {
                file: file.to_string(),
                expected: schema,
                artifact,
            });
        }
    }
    if let Some(expected) = spec_hash {
        let recorded = header.spec_hash.as_ref().and_then(|s| s.as_str());
        if recorded != Some(expected) {
            return Err(FormatError::OtherSpec {
                file: file.to_string(),
                recorded: recorded.unwrap_or("no hash").to_string(),
                expected: expected.to_string(),
                artifact,
            });
        }
    }
    let mut de = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| FormatError::Shape {
        file: file.to_string(),
        path: e.path().to_string(),
        source: e.into_inner(),
    })
}
