//! Building and running the server: connect and migrate, make sure an admin
//! exists, bind the listener (first, so tests can bind port 0 and read it), then serve
//! until a shutdown signal, finishing in-flight requests.

use std::net::SocketAddr;

use anyhow::Context;
use tokio::net::TcpListener;

use crate::config::Config;
use crate::db::{self, Db};
use crate::domain::Role;
use crate::state::AppState;

/// A bound, ready-to-serve application.
pub struct Application {
    listener: TcpListener,
    state: AppState,
}

impl Application {
    /// Connects to the configured database, migrates, bootstraps and binds.
    pub async fn build(config: Config) -> anyhow::Result<Self> {
        if config.database_url.is_none() {
            std::fs::create_dir_all(&config.data_dir).with_context(|| {
                format!("creating data directory {}", config.data_dir.display())
            })?;
        }
        let db = Db::connect_with(&config.effective_database_url(), &config.db).await?;
        Self::build_with_db(config, db).await
    }

    /// As [`Application::build`], on an already connected database.
    pub async fn build_with_db(config: Config, db: Db) -> anyhow::Result<Self> {
        ensure_admin(&db, config.admin_password.as_deref()).await?;
        let stale = crate::samples::remove_stale_spools(&config.data_dir.join("spool"));
        if stale > 0 {
            tracing::info!(
                stale,
                "removed the upload spools of server processes that were stopped mid-upload"
            );
        }
        if config.demo {
            crate::demo::load(&db)
                .await
                .context("loading the demo data")?;
        }
        let listener = TcpListener::bind(config.addr)
            .await
            .with_context(|| format!("binding {}", config.addr))?;
        if !config.web_dir.join(crate::http::UPLOT_DIST).is_dir() {
            tracing::warn!(
                web_dir = %config.web_dir.display(),
                "the web UI's chart library is missing: run scripts/setup-web (npm ci in web/)"
            );
        }
        let state = AppState::new(db, config);
        Ok(Self { listener, state })
    }

    /// The address actually bound.
    pub fn local_addr(&self) -> SocketAddr {
        self.listener
            .local_addr()
            .unwrap_or_else(|_| self.state.config.addr)
    }

    /// The shared state (for tests).
    pub fn state(&self) -> &AppState {
        &self.state
    }

    /// Serves until `shutdown` completes, then drains in-flight requests and closes the pool.
    pub async fn run_until(
        self,
        shutdown: impl std::future::Future<Output = ()> + Send + 'static,
    ) -> anyhow::Result<()> {
        let db = self.state.db.clone();
        if let Db::Postgres(pool) = &db {
            // Live fan-out between replicas; ends when the pool is closed below.
            tokio::spawn(crate::live::listen(
                pool.clone(),
                db.clone(),
                self.state.live.clone(),
            ));
        }
        let header_read_timeout = self.state.config.header_read_timeout;
        let app = crate::http::app(self.state);
        crate::http::serve::serve(self.listener, app, header_read_timeout, shutdown).await;
        db.close().await;
        Ok(())
    }

    /// Serves until Ctrl-C or SIGTERM.
    pub async fn run_until_stopped(self) -> anyhow::Result<()> {
        self.run_until(shutdown_signal()).await
    }
}

/// Completes on Ctrl-C or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = terminate => {},
    }
    tracing::info!("shutdown signal received; finishing in-flight requests");
}

/// Creates the first admin when there are no users: with `password`, or a generated
/// one printed once on stderr.
pub async fn ensure_admin(db: &Db, password: Option<&str>) -> anyhow::Result<()> {
    if db::users::count(db).await? > 0 {
        return Ok(());
    }
    let (password, generated) = match password {
        Some(p) => (p.to_string(), false),
        None => (crate::auth::generate_password(), true),
    };
    let hash = crate::auth::hash_password(&password).map_err(|e| anyhow::anyhow!("{e}"))?;
    db::users::create(db, "admin", &hash, Role::Admin)
        .await
        .context("creating the first admin")?;
    if generated {
        eprintln!(
            "\n  Created the first user: admin\n  Password (shown once): {password}\n  Set VIBROLAB_ADMIN_PASSWORD to choose it instead.\n"
        );
    } else {
        tracing::info!("created the first admin from VIBROLAB_ADMIN_PASSWORD");
    }
    Ok(())
}
