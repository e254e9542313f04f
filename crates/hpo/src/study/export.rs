//! The trials as CSV, with the columns of Optuna's `trials_dataframe`.

use std::path::Path;

use serde_json::Value;

use super::Study;
use crate::error::{Error, Result};

impl Study {
    /// Writes the trials as CSV, one row per trial with Optuna's `trials_dataframe` columns:
    /// `number, value, datetime_start, datetime_complete, params_*, user_attrs_*, state`.
    pub fn write_csv<W: std::io::Write>(&self, out: W) -> Result<()> {
        let trials = self.trials()?;
        let params: std::collections::BTreeSet<&String> =
            trials.iter().flat_map(|t| t.params.keys()).collect();
        let attrs: std::collections::BTreeSet<&String> =
            trials.iter().flat_map(|t| t.user_attrs.keys()).collect();
        let mut w = csv::Writer::from_writer(out);
        let mut header = vec![
            "number".to_owned(),
            "value".into(),
            "datetime_start".into(),
            "datetime_complete".into(),
        ];
        header.extend(params.iter().map(|p| format!("params_{p}")));
        header.extend(attrs.iter().map(|a| format!("user_attrs_{a}")));
        header.push("state".into());
        w.write_record(&header)?;
        for t in &trials {
            let mut row = vec![
                t.number.to_string(),
                t.value().map(|v| v.to_string()).unwrap_or_default(),
                t.datetime_start.clone().unwrap_or_default(),
                t.datetime_complete.clone().unwrap_or_default(),
            ];
            row.extend(
                params
                    .iter()
                    .map(|p| t.param(p).map(|v| v.to_string()).unwrap_or_default()),
            );
            row.extend(attrs.iter().map(|a| match t.user_attrs.get(*a) {
                Some(Value::String(s)) => s.clone(),
                Some(v) => v.to_string(),
                None => String::new(),
            }));
            row.push(t.state.name().to_owned());
            w.write_record(&row)?;
        }
        w.flush().map_err(|e| Error::Csv(e.into()))?;
        Ok(())
    }

    /// Writes the CSV export to `path` atomically (a temporary file renamed into place).
    pub fn export_csv(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let io = |e| Error::Io {
            path: path.to_owned(),
            source: e,
        };
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(format!(".tmp{}", std::process::id()));
        let tmp = std::path::PathBuf::from(tmp);
        let file = std::fs::File::create(&tmp).map_err(io)?;
        self.write_csv(std::io::BufWriter::new(&file))?;
        file.sync_all().map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }
}
