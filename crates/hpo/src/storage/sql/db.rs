//! One connection to an SQL database, SQLite (`rusqlite`, SQLite bundled) or PostgreSQL
//! (`postgres`), behind the few calls the storage needs: statements with `?` placeholders and
//! values of four kinds, and exclusive transactions.
//!
//! Optuna's schema types its columns (PostgreSQL enums, `INTEGER` ids, `TIMESTAMP`s); the
//! PostgreSQL side converts each value to the type its placeholder has, so one SQL text serves
//! both databases.

use std::error::Error as StdError;
use std::time::Duration;

use bytes::BytesMut;
use postgres::types::{FromSql, IsNull, Kind, ToSql, Type, to_sql_checked};

/// A value bound to a placeholder or read from a column.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum SqlValue {
    /// SQL `NULL`.
    Null,
    /// An integer.
    Int(i64),
    /// A float.
    Real(f64),
    /// Text: strings, enum labels, and times as `YYYY-MM-DD HH:MM:SS.ffffff`.
    Text(String),
}

impl SqlValue {
    /// The integer, if this is one.
    pub(super) fn int(&self) -> Option<i64> {
        match self {
            SqlValue::Int(i) => Some(*i),
            _ => None,
        }
    }

    /// The number (an integer read as a float too), if this is one.
    pub(super) fn real(&self) -> Option<f64> {
        match self {
            SqlValue::Real(x) => Some(*x),
            SqlValue::Int(i) => Some(*i as f64),
            _ => None,
        }
    }

    /// The text, if this is text.
    pub(super) fn text(&self) -> Option<&str> {
        match self {
            SqlValue::Text(s) => Some(s),
            _ => None,
        }
    }
}

impl From<i64> for SqlValue {
    fn from(v: i64) -> Self {
        SqlValue::Int(v)
    }
}

impl From<usize> for SqlValue {
    fn from(v: usize) -> Self {
        SqlValue::Int(v as i64)
    }
}

impl From<f64> for SqlValue {
    fn from(v: f64) -> Self {
        SqlValue::Real(v)
    }
}

impl From<&str> for SqlValue {
    fn from(v: &str) -> Self {
        SqlValue::Text(v.to_owned())
    }
}

impl From<String> for SqlValue {
    fn from(v: String) -> Self {
        SqlValue::Text(v)
    }
}

impl<T: Into<SqlValue>> From<Option<T>> for SqlValue {
    fn from(v: Option<T>) -> Self {
        v.map_or(SqlValue::Null, Into::into)
    }
}

/// The time format of Optuna's datetime columns as SQLAlchemy writes them to SQLite.
pub(super) const TIME_FORMAT: &str = "%Y-%m-%d %H:%M:%S%.6f";

/// Which database a connection talks to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Dialect {
    /// SQLite.
    Sqlite,
    /// PostgreSQL.
    Postgres,
}

/// An open connection.
pub(super) enum Db {
    /// A SQLite database file.
    Sqlite(rusqlite::Connection),
    /// A PostgreSQL session.
    Postgres(Box<postgres::Client>),
}

/// A database error as text (the storage wraps it with the database's address).
pub(super) type DbResult<T> = std::result::Result<T, String>;

/// How long a SQLite writer waits for another's transaction before giving up.
const SQLITE_BUSY_TIMEOUT: Duration = Duration::from_secs(120);

/// The key of the PostgreSQL advisory lock that serialises writers (any constant would do;
/// this one spells "optuna" in ASCII).
const PG_WRITE_LOCK: i64 = 0x6f70_7475_6e61;

impl Db {
    /// Opens (creating) the SQLite database at `path`.
    pub(super) fn sqlite(path: &std::path::Path) -> DbResult<Self> {
        let c = rusqlite::Connection::open(path).map_err(|e| e.to_string())?;
        c.busy_timeout(SQLITE_BUSY_TIMEOUT)
            .map_err(|e| e.to_string())?;
        Ok(Db::Sqlite(c))
    }

    /// Connects to the PostgreSQL database at `url` (`postgresql://user:pass@host:port/db`).
    pub(super) fn postgres(url: &str) -> DbResult<Self> {
        let mut config: postgres::Config =
            url.parse().map_err(|e: postgres::Error| e.to_string())?;
        config.connect_timeout(Duration::from_secs(10));
        let client = config.connect(postgres::NoTls).map_err(|e| pg_error(&e))?;
        Ok(Db::Postgres(Box::new(client)))
    }

    /// Which database this is.
    pub(super) fn dialect(&self) -> Dialect {
        match self {
            Db::Sqlite(_) => Dialect::Sqlite,
            Db::Postgres(_) => Dialect::Postgres,
        }
    }

    /// Runs statements without parameters (schema creation).
    pub(super) fn batch(&mut self, sql: &str) -> DbResult<()> {
        match self {
            Db::Sqlite(c) => c.execute_batch(sql).map_err(|e| e.to_string()),
            Db::Postgres(c) => c.batch_execute(sql).map_err(|e| pg_error(&e)),
        }
    }

    /// Runs one statement; returns the rows it changed.
    pub(super) fn execute(&mut self, sql: &str, params: &[SqlValue]) -> DbResult<u64> {
        match self {
            Db::Sqlite(c) => {
                let values = params.iter().map(to_sqlite);
                c.execute(sql, rusqlite::params_from_iter(values))
                    .map(|n| n as u64)
                    .map_err(|e| format!("{e} in `{sql}`"))
            }
            Db::Postgres(c) => {
                let refs: Vec<&(dyn ToSql + Sync)> =
                    params.iter().map(|p| p as &(dyn ToSql + Sync)).collect();
                c.execute(numbered(sql).as_str(), &refs)
                    .map_err(|e| format!("{} in `{sql}`", pg_error(&e)))
            }
        }
    }

    /// Runs one query; returns its rows.
    pub(super) fn query(&mut self, sql: &str, params: &[SqlValue]) -> DbResult<Vec<Vec<SqlValue>>> {
        match self {
            Db::Sqlite(c) => {
                let mut stmt = c
                    .prepare_cached(sql)
                    .map_err(|e| format!("{e} in `{sql}`"))?;
                let width = stmt.column_count();
                let values = params.iter().map(to_sqlite);
                let rows = stmt
                    .query_map(rusqlite::params_from_iter(values), |row| {
                        (0..width)
                            .map(|i| row.get::<_, rusqlite::types::Value>(i).map(from_sqlite))
                            .collect::<rusqlite::Result<Vec<_>>>()
                    })
                    .map_err(|e| format!("{e} in `{sql}`"))?;
                rows.collect::<rusqlite::Result<Vec<_>>>()
                    .map_err(|e| format!("{e} in `{sql}`"))
            }
            Db::Postgres(c) => {
                let refs: Vec<&(dyn ToSql + Sync)> =
                    params.iter().map(|p| p as &(dyn ToSql + Sync)).collect();
                let rows = c
                    .query(numbered(sql).as_str(), &refs)
                    .map_err(|e| format!("{} in `{sql}`", pg_error(&e)))?;
                rows.iter()
                    .map(|row| {
                        (0..row.len())
                            .map(|i| row.try_get::<_, SqlValue>(i))
                            .collect::<Result<Vec<_>, _>>()
                            .map_err(|e| format!("{} in `{sql}`", pg_error(&e)))
                    })
                    .collect()
            }
        }
    }

    /// Starts a transaction in which this connection is the only writer of the database
    /// until [`Db::commit`] or [`Db::rollback`].
    pub(super) fn begin_exclusive(&mut self) -> DbResult<()> {
        match self {
            Db::Sqlite(c) => c
                .execute_batch("BEGIN IMMEDIATE")
                .map_err(|e| e.to_string()),
            Db::Postgres(c) => c
                .batch_execute(&format!(
                    "BEGIN; SELECT pg_advisory_xact_lock({PG_WRITE_LOCK})"
                ))
                .map_err(|e| pg_error(&e)),
        }
    }

    /// Starts a transaction that reads one consistent snapshot.
    pub(super) fn begin_read(&mut self) -> DbResult<()> {
        match self {
            Db::Sqlite(c) => c.execute_batch("BEGIN DEFERRED").map_err(|e| e.to_string()),
            Db::Postgres(c) => c
                .batch_execute("BEGIN ISOLATION LEVEL REPEATABLE READ READ ONLY")
                .map_err(|e| pg_error(&e)),
        }
    }

    /// Commits the open transaction.
    pub(super) fn commit(&mut self) -> DbResult<()> {
        self.batch("COMMIT")
    }

    /// Abandons the open transaction (errors are ignored: there may be none open).
    pub(super) fn rollback(&mut self) {
        let _ = self.batch("ROLLBACK");
    }
}

/// A PostgreSQL error with the server's message, which `Display` leaves out.
fn pg_error(e: &postgres::Error) -> String {
    match e.as_db_error() {
        Some(db) => format!("{e}: {}", db.message()),
        None => match e.source() {
            Some(source) => format!("{e}: {source}"),
            None => e.to_string(),
        },
    }
}

/// `sql` with its `?` placeholders numbered `$1, $2, …` as PostgreSQL wants them (the
/// storage's statements hold no `?` in literals).
fn numbered(sql: &str) -> String {
    let mut out = String::with_capacity(sql.len() + 8);
    let mut n = 0;
    for c in sql.chars() {
        if c == '?' {
            n += 1;
            out.push_str(&format!("${n}"));
        } else {
            out.push(c);
        }
    }
    out
}

fn to_sqlite(v: &SqlValue) -> rusqlite::types::Value {
    use rusqlite::types::Value;
    match v {
        SqlValue::Null => Value::Null,
        SqlValue::Int(i) => Value::Integer(*i),
        SqlValue::Real(x) => Value::Real(*x),
        SqlValue::Text(s) => Value::Text(s.clone()),
    }
}

fn from_sqlite(v: rusqlite::types::Value) -> SqlValue {
    use rusqlite::types::Value;
    match v {
        Value::Null => SqlValue::Null,
        Value::Integer(i) => SqlValue::Int(i),
        Value::Real(x) => SqlValue::Real(x),
        Value::Text(s) => SqlValue::Text(s),
        Value::Blob(b) => SqlValue::Text(String::from_utf8_lossy(&b).into_owned()),
    }
}

type BoxError = Box<dyn StdError + Sync + Send>;

impl ToSql for SqlValue {
    fn to_sql(&self, ty: &Type, out: &mut BytesMut) -> Result<IsNull, BoxError> {
        match self {
            SqlValue::Null => Ok(IsNull::Yes),
            SqlValue::Int(i) => match *ty {
                Type::INT2 => i16::try_from(*i)?.to_sql(ty, out),
                Type::INT4 => i32::try_from(*i)?.to_sql(ty, out),
                Type::INT8 => i.to_sql(ty, out),
                Type::FLOAT8 => (*i as f64).to_sql(ty, out),
                Type::BOOL => (*i != 0).to_sql(ty, out),
                _ => Err(format!("an integer cannot go into a column of type {ty}").into()),
            },
            SqlValue::Real(x) => match *ty {
                Type::FLOAT8 => x.to_sql(ty, out),
                Type::FLOAT4 => (*x as f32).to_sql(ty, out),
                _ => Err(format!("a float cannot go into a column of type {ty}").into()),
            },
            SqlValue::Text(s) => match *ty {
                Type::TIMESTAMP => {
                    chrono::NaiveDateTime::parse_from_str(s, TIME_FORMAT)?.to_sql(ty, out)
                }
                // Text types and enums both travel as their UTF-8 text.
                _ if matches!(ty.kind(), Kind::Enum(_)) || <&str as ToSql>::accepts(ty) => {
                    out.extend_from_slice(s.as_bytes());
                    Ok(IsNull::No)
                }
                _ => Err(format!("text cannot go into a column of type {ty}").into()),
            },
        }
    }

    fn accepts(_: &Type) -> bool {
        true
    }

    to_sql_checked!();
}

impl<'a> FromSql<'a> for SqlValue {
    fn from_sql(ty: &Type, raw: &'a [u8]) -> Result<Self, BoxError> {
        Ok(match *ty {
            Type::INT2 => SqlValue::Int(i16::from_sql(ty, raw)?.into()),
            Type::INT4 => SqlValue::Int(i32::from_sql(ty, raw)?.into()),
            Type::INT8 => SqlValue::Int(i64::from_sql(ty, raw)?),
            Type::FLOAT4 => SqlValue::Real(f32::from_sql(ty, raw)?.into()),
            Type::FLOAT8 => SqlValue::Real(f64::from_sql(ty, raw)?),
            Type::BOOL => SqlValue::Int(bool::from_sql(ty, raw)?.into()),
            Type::TIMESTAMP => SqlValue::Text(
                chrono::NaiveDateTime::from_sql(ty, raw)?
                    .format(TIME_FORMAT)
                    .to_string(),
            ),
            _ => SqlValue::Text(std::str::from_utf8(raw)?.to_owned()),
        })
    }

    fn from_sql_null(_: &Type) -> Result<Self, BoxError> {
        Ok(SqlValue::Null)
    }

    fn accepts(_: &Type) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_are_numbered_in_order() {
        assert_eq!(
            numbered("INSERT INTO t(a, b) VALUES (?, ?)"),
            "INSERT INTO t(a, b) VALUES ($1, $2)"
        );
        assert_eq!(numbered("SELECT 1"), "SELECT 1");
    }
}
