//! Reading scene text into a [`SceneDef`]: RON with implicit `Some`, every
//! syntax fault named by line, column and field path.
//!
//! Not here: checking the values read (`check`).

use crate::error::{SceneError, SceneErrorKind};
use crate::schema::SceneDef;

/// Options of the RON reader: `implicit_some` lets `normal: Oct16` stand for
/// `normal: Some(Oct16)` (both are accepted).
fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

pub(crate) fn parse_def(text: &str, file: &str) -> Result<SceneDef, SceneError> {
    let syntax = |e: ron::error::SpannedError, field: String| {
        SceneError::new(SceneErrorKind::Syntax {
            file: file.to_string(),
            line: e.position.line,
            col: e.position.col,
            field,
            message: e.code.to_string(),
        })
    };
    let mut de = ron::Deserializer::from_str_with_options(text, ron_options()).map_err(|e| syntax(e, ".".into()))?;
    let res: Result<SceneDef, serde_path_to_error::Error<ron::Error>> = serde_path_to_error::deserialize(&mut de);
    match res {
        Ok(def) => {
            de.end().map_err(|e| syntax(de.span_error(e), ".".into()))?;
            Ok(def)
        }
        Err(e) => {
            let field = e.path().to_string();
            let inner = e.into_inner();
            Err(syntax(de.span_error(inner), field))
        }
    }
}
