//! Reading scene text into a [`SceneDef`]: RON with implicit `Some`, every
//! syntax fault named by line, column and field path.
//!
//! Not here: checking the values read (`check`).

use serde::de::DeserializeOwned;

use crate::error::{SceneError, SceneErrorKind};
use crate::schema::SceneDef;

/// Options of the RON reader: `implicit_some` lets `normal: Oct16` stand for
/// `normal: Some(Oct16)` (both are accepted).
fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

pub(crate) fn parse_def(text: &str, file: &str) -> Result<SceneDef, SceneError> {
    parse_ron(text, file, ron_options())
}

/// Any RON value from `text` with these reader options, each syntax fault a
/// `Syntax` error naming `file`, line, column and the field's path (the
/// scene files and the camera blocks share it).
pub(crate) fn parse_ron<T: DeserializeOwned>(text: &str, file: &str, options: ron::Options) -> Result<T, SceneError> {
    let syntax = |e: ron::error::SpannedError, field: String| {
        SceneError::new(SceneErrorKind::Syntax {
            file: file.to_string(),
            line: e.position.line,
            col: e.position.col,
            field,
            message: e.code.to_string(),
        })
    };
    let mut de = ron::Deserializer::from_str_with_options(text, options).map_err(|e| syntax(e, ".".into()))?;
    let res: Result<T, serde_path_to_error::Error<ron::Error>> = serde_path_to_error::deserialize(&mut de);
    match res {
        Ok(v) => {
            de.end().map_err(|e| syntax(de.span_error(e), ".".into()))?;
            Ok(v)
        }
        Err(e) => {
            let field = e.path().to_string();
            let inner = e.into_inner();
            Err(syntax(de.span_error(inner), field))
        }
    }
}
