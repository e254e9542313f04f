//! Optuna's RDB schema (schema version 12, alembic revision `v3.2.0.a`, unchanged from Optuna
//! 3.2 to 5.1): created in an empty database exactly as Optuna's SQLAlchemy models create it,
//! and checked in a database that holds one.

use super::db::{Db, DbResult, Dialect};

/// The alembic revision of the schema this storage reads and writes.
pub(super) const ALEMBIC_REVISION: &str = "v3.2.0.a";

/// Optuna's `models.SCHEMA_VERSION`, kept in `version_info` beside the alembic revision.
const SCHEMA_VERSION: i64 = 12;

/// The tables in creation order, with `{id}`, `{float}`, `{datetime}` and the enum types
/// `{direction}`, `{state}`, `{value_type}`, `{intermediate_type}` left to the dialect.
const TABLES: &str = r#"
CREATE TABLE studies (
    study_id {id},
    study_name VARCHAR(512) NOT NULL,
    PRIMARY KEY (study_id)
);
CREATE UNIQUE INDEX ix_studies_study_name ON studies (study_name);
CREATE TABLE version_info (
    version_info_id INTEGER NOT NULL,
    schema_version INTEGER,
    library_version VARCHAR(256),
    PRIMARY KEY (version_info_id),
    CHECK (version_info_id=1)
);
CREATE TABLE study_directions (
    study_direction_id {id},
    direction {direction} NOT NULL,
    study_id INTEGER NOT NULL,
    objective INTEGER NOT NULL,
    PRIMARY KEY (study_direction_id),
    UNIQUE (study_id, objective),
    FOREIGN KEY(study_id) REFERENCES studies (study_id)
);
CREATE TABLE study_user_attributes (
    study_user_attribute_id {id},
    study_id INTEGER,
    "key" VARCHAR(512),
    value_json TEXT,
    PRIMARY KEY (study_user_attribute_id),
    UNIQUE (study_id, "key"),
    FOREIGN KEY(study_id) REFERENCES studies (study_id)
);
CREATE TABLE study_system_attributes (
    study_system_attribute_id {id},
    study_id INTEGER,
    "key" VARCHAR(512),
    value_json TEXT,
    PRIMARY KEY (study_system_attribute_id),
    UNIQUE (study_id, "key"),
    FOREIGN KEY(study_id) REFERENCES studies (study_id)
);
CREATE TABLE trials (
    trial_id {id},
    number INTEGER,
    study_id INTEGER,
    state {state} NOT NULL,
    datetime_start {datetime},
    datetime_complete {datetime},
    PRIMARY KEY (trial_id),
    FOREIGN KEY(study_id) REFERENCES studies (study_id)
);
CREATE INDEX ix_trials_study_id ON trials (study_id);
CREATE TABLE trial_user_attributes (
    trial_user_attribute_id {id},
    trial_id INTEGER,
    "key" VARCHAR(512),
    value_json TEXT,
    PRIMARY KEY (trial_user_attribute_id),
    UNIQUE (trial_id, "key"),
    FOREIGN KEY(trial_id) REFERENCES trials (trial_id)
);
CREATE TABLE trial_system_attributes (
    trial_system_attribute_id {id},
    trial_id INTEGER,
    "key" VARCHAR(512),
    value_json TEXT,
    PRIMARY KEY (trial_system_attribute_id),
    UNIQUE (trial_id, "key"),
    FOREIGN KEY(trial_id) REFERENCES trials (trial_id)
);
CREATE TABLE trial_params (
    param_id {id},
    trial_id INTEGER,
    param_name VARCHAR(512),
    param_value {float},
    distribution_json TEXT,
    PRIMARY KEY (param_id),
    UNIQUE (trial_id, param_name),
    FOREIGN KEY(trial_id) REFERENCES trials (trial_id)
);
CREATE TABLE trial_values (
    trial_value_id {id},
    trial_id INTEGER NOT NULL,
    objective INTEGER NOT NULL,
    value {float},
    value_type {value_type} NOT NULL,
    PRIMARY KEY (trial_value_id),
    UNIQUE (trial_id, objective),
    FOREIGN KEY(trial_id) REFERENCES trials (trial_id)
);
CREATE TABLE trial_intermediate_values (
    trial_intermediate_value_id {id},
    trial_id INTEGER NOT NULL,
    step INTEGER NOT NULL,
    intermediate_value {float},
    intermediate_value_type {intermediate_type} NOT NULL,
    PRIMARY KEY (trial_intermediate_value_id),
    UNIQUE (trial_id, step),
    FOREIGN KEY(trial_id) REFERENCES trials (trial_id)
);
CREATE TABLE trial_heartbeats (
    trial_heartbeat_id {id},
    trial_id INTEGER NOT NULL,
    heartbeat {datetime} NOT NULL,
    PRIMARY KEY (trial_heartbeat_id),
    UNIQUE (trial_id),
    FOREIGN KEY(trial_id) REFERENCES trials (trial_id)
);
CREATE TABLE alembic_version (
    version_num VARCHAR(32) NOT NULL,
    CONSTRAINT alembic_version_pkc PRIMARY KEY (version_num)
);
"#;

/// PostgreSQL's enum types, which SQLAlchemy names after Optuna's Python enums.
const PG_ENUMS: &str = "
CREATE TYPE studydirection AS ENUM ('NOT_SET', 'MINIMIZE', 'MAXIMIZE');
CREATE TYPE trialstate AS ENUM ('RUNNING', 'COMPLETE', 'PRUNED', 'FAIL', 'WAITING');
CREATE TYPE trialvaluetype AS ENUM ('FINITE', 'INF_POS', 'INF_NEG');
CREATE TYPE trialintermediatevaluetype AS ENUM ('FINITE', 'INF_POS', 'INF_NEG', 'NAN');
";

/// The DDL of the whole schema for `dialect`.
fn ddl(dialect: Dialect) -> String {
    let (id, float, datetime, enums) = match dialect {
        // SQLite: SQLAlchemy's enums are VARCHARs as long as their longest label.
        Dialect::Sqlite => (
            "INTEGER NOT NULL",
            "FLOAT",
            "DATETIME",
            ["VARCHAR(8)", "VARCHAR(8)", "VARCHAR(7)", "VARCHAR(7)"],
        ),
        Dialect::Postgres => (
            "SERIAL NOT NULL",
            "DOUBLE PRECISION",
            "TIMESTAMP WITHOUT TIME ZONE",
            [
                "studydirection",
                "trialstate",
                "trialvaluetype",
                "trialintermediatevaluetype",
            ],
        ),
    };
    let tables = TABLES
        .replace("{id}", id)
        .replace("{float}", float)
        .replace("{datetime}", datetime)
        .replace("{direction}", enums[0])
        .replace("{state}", enums[1])
        .replace("{value_type}", enums[2])
        .replace("{intermediate_type}", enums[3]);
    match dialect {
        Dialect::Sqlite => tables,
        Dialect::Postgres => format!("{PG_ENUMS}{tables}"),
    }
}

/// Whether the database holds Optuna's tables (looked up by the `studies` table).
fn has_tables(db: &mut Db) -> DbResult<bool> {
    let sql = match db.dialect() {
        Dialect::Sqlite => "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = ?",
        Dialect::Postgres => {
            "SELECT COUNT(*) FROM information_schema.tables \
             WHERE table_schema = current_schema() AND table_name = ?"
        }
    };
    let rows = db.query(sql, &["studies".into()])?;
    Ok(rows.first().and_then(|r| r[0].int()).unwrap_or(0) > 0)
}

/// Creates the schema in an empty database, or checks that a database with tables holds the
/// schema revision this storage speaks. Runs inside the caller's exclusive transaction, so
/// workers starting together create it once.
pub(super) fn create_or_check(db: &mut Db) -> DbResult<()> {
    if !has_tables(db)? {
        db.batch(&ddl(db.dialect()))?;
        db.execute(
            "INSERT INTO version_info (version_info_id, schema_version, library_version) \
             VALUES (1, ?, ?)",
            &[
                SCHEMA_VERSION.into(),
                concat!("footstep-rl hpo ", env!("CARGO_PKG_VERSION")).into(),
            ],
        )?;
        db.execute(
            "INSERT INTO alembic_version (version_num) VALUES (?)",
            &[ALEMBIC_REVISION.into()],
        )?;
        return Ok(());
    }
    let revision = db
        .query("SELECT version_num FROM alembic_version", &[])
        .map_err(|e| format!("it has a `studies` table but no Optuna schema version ({e})"))?;
    match revision.first().and_then(|r| r[0].text()) {
        Some(ALEMBIC_REVISION) => Ok(()),
        Some(other) => Err(format!(
            "its Optuna schema is at revision {other}, this program reads {ALEMBIC_REVISION} \
             (Optuna 3.2 to 5.1); `optuna storage upgrade --storage URL` brings an older one \
             up to date"
        )),
        None => Err(format!(
            "its alembic_version table is empty (expected revision {ALEMBIC_REVISION})"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::super::db::SqlValue;
    use super::*;

    #[test]
    fn the_schema_leaves_no_placeholder_for_either_dialect() {
        for d in [Dialect::Sqlite, Dialect::Postgres] {
            let sql = ddl(d);
            assert!(!sql.contains('{'), "{d:?}: {sql}");
            assert_eq!(sql.matches("CREATE TABLE").count(), 13);
        }
        assert_eq!(ddl(Dialect::Postgres).matches("CREATE TYPE").count(), 4);
    }

    #[test]
    fn an_empty_sqlite_database_gets_the_schema_once() {
        let dir = tempfile::tempdir().unwrap();
        let mut db = Db::sqlite(&dir.path().join("s.db")).unwrap();
        create_or_check(&mut db).unwrap();
        create_or_check(&mut db).unwrap();
        let v = db
            .query("SELECT schema_version FROM version_info", &[])
            .unwrap();
        assert_eq!(v, vec![vec![SqlValue::Int(12)]]);
        db.execute("UPDATE alembic_version SET version_num = 'v2.4.0.a'", &[])
            .unwrap();
        let e = create_or_check(&mut db).unwrap_err();
        assert!(e.contains("v2.4.0.a"), "{e}");
    }
}
