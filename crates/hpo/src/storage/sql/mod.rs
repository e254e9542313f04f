//! [`SqlStorage`]: studies in an SQL database with Optuna's RDB schema, SQLite or PostgreSQL,
//! read and written by Optuna's `RDBStorage` and `optuna-dashboard` too.
//!
//! Every change runs in one transaction in which this worker is the database's only writer
//! (SQLite's `BEGIN IMMEDIATE`, a PostgreSQL advisory lock): it reads the current state, checks
//! the operation against it with the rules every storage shares ([`Replay::check`]) and writes
//! it. So workers on many hosts can share one PostgreSQL study, and a worker killed in the
//! middle of a change leaves nothing of it behind.

mod db;
mod load;
mod names;
mod schema;
mod write;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Mutex;

use db::Db;
use load::TrialCache;

use super::Storage;
use super::replay::{Committed, JournalOp, Replay};
use crate::error::{Error, Result};

/// Where an SQL storage lives, parsed from an SQLAlchemy-style URL.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Target {
    /// `sqlite:///relative.db` or `sqlite:////absolute.db`.
    Sqlite(PathBuf),
    /// `postgresql://user:password@host:port/database` (also `postgres://` and
    /// `postgresql+driver://`, the driver ignored).
    Postgres(String),
}

/// Whether `text` is an SQL storage URL (rather than a journal file's path).
pub(super) fn is_url(text: &str) -> bool {
    text.contains("://")
}

fn parse(url: &str) -> std::result::Result<Target, String> {
    let Some((scheme, rest)) = url.split_once("://") else {
        return Err("not a URL (expected sqlite:///FILE or postgresql://HOST/DB)".into());
    };
    let dialect = scheme.split('+').next().unwrap_or(scheme);
    match dialect {
        "sqlite" => {
            // SQLAlchemy: three slashes then a relative path, four for an absolute one.
            let Some(path) = rest.strip_prefix('/') else {
                return Err("a SQLite URL has three slashes before its file \
                            (sqlite:///study.db, sqlite:////abs/study.db)"
                    .into());
            };
            if path.is_empty() || path == ":memory:" {
                return Err("a SQLite URL needs a file (an in-memory database would be \
                            lost at exit: leave --storage out for that)"
                    .into());
            }
            Ok(Target::Sqlite(PathBuf::from(path)))
        }
        "postgresql" | "postgres" => Ok(Target::Postgres(format!("postgresql://{rest}"))),
        "mysql" | "mariadb" | "oracle" | "mssql" => Err(format!(
            "{dialect} is not supported: use SQLite (sqlite:///FILE) or PostgreSQL \
             (postgresql://HOST/DB)"
        )),
        other => Err(format!(
            "unknown database `{other}` (expected sqlite:///FILE or postgresql://HOST/DB)"
        )),
    }
}

/// `url` without its password, for messages.
fn redacted(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else {
        return url.to_owned();
    };
    match rest.split_once('@') {
        Some((user, host)) if user.contains(':') => {
            let name = user.split(':').next().unwrap_or("");
            format!("{scheme}://{name}:***@{host}")
        }
        _ => url.to_owned(),
    }
}

struct Connection {
    db: Db,
    cache: TrialCache,
}

/// A study store in an SQL database with Optuna's schema (SQLite file or PostgreSQL server),
/// shared by any number of processes and hosts.
pub struct SqlStorage {
    url: String,
    connection: Mutex<Connection>,
}

impl std::fmt::Debug for SqlStorage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SqlStorage")
            .field("url", &self.url)
            .finish()
    }
}

impl SqlStorage {
    /// Connects to the database at `url` (`sqlite:///study.db`, `sqlite:////abs/study.db`,
    /// `postgresql://user:password@host:port/db`), creating Optuna's tables in an empty
    /// database and refusing one whose schema revision this program does not speak.
    pub fn open(url: &str) -> Result<Self> {
        let shown = redacted(url);
        let fail = |reason: String| Error::Database {
            url: shown.clone(),
            reason,
        };
        let db = match parse(url).map_err(fail)? {
            Target::Sqlite(path) => {
                if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
                    && !dir.is_dir()
                {
                    return Err(fail(format!("directory {} does not exist", dir.display())));
                }
                Db::sqlite(&path)
            }
            Target::Postgres(address) => Db::postgres(&address),
        }
        .map_err(fail)?;
        let s = Self {
            url: shown.clone(),
            connection: Mutex::new(Connection {
                db,
                cache: TrialCache::default(),
            }),
        };
        s.exclusive(|db, _| Ok(schema::create_or_check(db)?))?;
        Ok(s)
    }

    /// The database's URL, without its password.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// Runs `f` in a transaction in which this connection is the only writer; commits what
    /// it did if it succeeds, else rolls it back.
    fn exclusive<T>(
        &self,
        f: impl FnOnce(&mut Db, &mut TrialCache) -> std::result::Result<T, Refusal>,
    ) -> Result<T> {
        let mut c = self.connection.lock().unwrap_or_else(|e| e.into_inner());
        let Connection { db, cache } = &mut *c;
        db.begin_exclusive().map_err(|e| self.error(e))?;
        match f(db, cache) {
            Ok(out) => match db.commit() {
                Ok(()) => Ok(out),
                Err(e) => {
                    db.rollback();
                    Err(self.error(e))
                }
            },
            Err(refusal) => {
                db.rollback();
                Err(match refusal {
                    Refusal::Rule(e) => e,
                    Refusal::Database(e) => self.error(e),
                })
            }
        }
    }

    fn error(&self, reason: String) -> Error {
        Error::Database {
            url: self.url.clone(),
            reason,
        }
    }
}

/// Why a transaction was abandoned: an operation the study's rules refuse, or a database
/// error.
enum Refusal {
    Rule(Error),
    Database(String),
}

impl From<String> for Refusal {
    fn from(e: String) -> Self {
        Refusal::Database(e)
    }
}

impl Storage for SqlStorage {
    fn commit(&self, op: JournalOp) -> Result<Committed> {
        self.exclusive(|db, cache| {
            let replay = load::load(db, cache)?;
            replay.check(&op).map_err(Refusal::Rule)?;
            Ok(write::write(db, &op)?)
        })
    }

    fn view(&self, f: &mut dyn FnMut(&Replay)) -> Result<()> {
        let mut c = self.connection.lock().unwrap_or_else(|e| e.into_inner());
        let Connection { db, cache } = &mut *c;
        db.begin_read().map_err(|e| self.error(e))?;
        let replay = load::load(db, cache);
        db.rollback();
        f(&replay.map_err(|e| self.error(e))?);
        Ok(())
    }

    fn record_heartbeat(&self, trial_id: usize) -> Result<()> {
        self.exclusive(|db, _| Ok(write::record_heartbeat(db, trial_id)?))
    }

    fn heartbeat_silences(&self, study_id: usize) -> Result<BTreeMap<usize, f64>> {
        let mut c = self.connection.lock().unwrap_or_else(|e| e.into_inner());
        load::heartbeat_silences(&mut c.db, study_id).map_err(|e| self.error(e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_name_sqlite_files_and_postgres_servers() {
        assert_eq!(
            parse("sqlite:///runs/hpo/a.db"),
            Ok(Target::Sqlite("runs/hpo/a.db".into()))
        );
        assert_eq!(
            parse("sqlite:////tmp/a.db"),
            Ok(Target::Sqlite("/tmp/a.db".into()))
        );
        assert_eq!(
            parse("postgresql+psycopg2://u:p@h:5432/db"),
            Ok(Target::Postgres("postgresql://u:p@h:5432/db".into()))
        );
        assert_eq!(
            parse("postgres://h/db"),
            Ok(Target::Postgres("postgresql://h/db".into()))
        );
        for bad in [
            "sqlite://",
            "sqlite:///",
            "sqlite://a.db",
            "mysql://h/db",
            "x://y",
        ] {
            assert!(parse(bad).is_err(), "{bad}");
        }
        assert_eq!(
            redacted("postgresql://u:secret@h/db"),
            "postgresql://u:***@h/db"
        );
        assert_eq!(redacted("postgresql://u@h/db"), "postgresql://u@h/db");
        assert!(is_url("sqlite:///a.db") && !is_url("runs/hpo/a.log"));
    }
}
