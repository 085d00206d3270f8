//! The database a test runs on: a fresh SQLite file by default, or, with
//! `CP_PPO_TEST_POSTGRES=1` (`scripts/test_clients.sh` runs the store, service and process
//! tests so), a fresh database in a throwaway PostgreSQL cluster that this test process starts:
//! `initdb` and `postgres` on a temporary directory and a free port, as the unprivileged
//! `postgres` user when the tests run as root (PostgreSQL refuses root), stopped when the test
//! process exits. Shared by the library's store tests and the integration tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// Whether this test run is on PostgreSQL.
pub fn on_postgres() -> bool {
    std::env::var("CP_PPO_TEST_POSTGRES").is_ok_and(|v| !v.is_empty() && v != "0")
}

/// A fresh database for one test: a SQLite file in `dir`, or a new PostgreSQL database.
pub fn url(dir: &Path) -> String {
    if on_postgres() {
        cluster().create_database()
    } else {
        sqlite_url(dir)
    }
}

/// A SQLite file in `dir`, for what only SQLite has (its file's size limit).
pub fn sqlite_url(dir: &Path) -> String {
    format!("sqlite://{}/test.db", dir.display())
}

struct Cluster {
    bin: PathBuf,
    port: u16,
}

fn cluster() -> &'static Cluster {
    static CLUSTER: OnceLock<Cluster> = OnceLock::new();
    CLUSTER.get_or_init(Cluster::start)
}

/// The folder of the PostgreSQL server's programs: where `initdb` is on the PATH, or Debian's
/// `/usr/lib/postgresql/<version>/bin` (its packages do not put them on the PATH).
fn postgres_bin() -> PathBuf {
    let on_path = std::env::var_os("PATH").and_then(|path| {
        std::env::split_paths(&path)
            .map(|dir| dir.join("initdb"))
            .find(|initdb| initdb.exists())
    });
    if let Some(initdb) = on_path {
        let real = std::fs::canonicalize(&initdb).unwrap_or(initdb);
        return real.parent().unwrap().to_path_buf();
    }
    let mut versions: Vec<PathBuf> = std::fs::read_dir("/usr/lib/postgresql")
        .map(|dirs| {
            dirs.filter_map(|d| d.ok())
                .map(|d| d.path().join("bin"))
                .collect()
        })
        .unwrap_or_default();
    versions.retain(|bin| bin.join("initdb").exists());
    // The newest: by version number (9.6 < 15).
    versions.sort_by_key(|bin| {
        let version = bin
            .parent()
            .and_then(|v| v.file_name())
            .and_then(|v| v.to_str());
        version.and_then(|v| v.split('.').next()?.parse::<u32>().ok())
    });
    versions.pop().unwrap_or_else(|| {
        panic!(
            "CP_PPO_TEST_POSTGRES is set but no PostgreSQL server is installed (no initdb on the \
             PATH or in /usr/lib/postgresql/*/bin); scripts/test_clients.sh installs it"
        )
    })
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|out| String::from_utf8_lossy(&out.stdout).trim() == "0")
}

/// `program args...` in `dir`, as the `postgres` user when this process is root (from a
/// folder that user can enter: PostgreSQL's programs return to it when they find themselves).
fn as_owner(program: &Path, dir: &Path) -> Command {
    let mut command = if is_root() {
        let mut command = Command::new("runuser");
        command.args(["-u", "postgres", "--"]).arg(program);
        command
    } else {
        Command::new(program)
    };
    command.current_dir(dir);
    command
}

/// A port nothing listens on now.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

impl Cluster {
    fn start() -> Cluster {
        let bin = postgres_bin();
        // Removed by the watcher below once the server has stopped.
        let dir = tempfile::Builder::new()
            .prefix("cp-ppo-postgres-")
            .tempdir()
            .unwrap()
            .keep();
        if is_root() {
            let status = Command::new("chown")
                .args(["-R", "postgres:"])
                .arg(&dir)
                .status()
                .unwrap();
            assert!(status.success(), "chown of the cluster's folder failed");
        }
        let data = dir.join("data");
        let initdb = as_owner(&bin.join("initdb"), &dir)
            .arg("-D")
            .arg(&data)
            .args([
                "-U",
                "postgres",
                "--auth=trust",
                "-E",
                "UTF8",
                "--locale=C",
                "--no-sync",
            ])
            .stdout(Stdio::null())
            .output()
            .unwrap();
        assert!(
            initdb.status.success(),
            "initdb failed: {}",
            String::from_utf8_lossy(&initdb.stderr)
        );
        let port = free_port();
        // The server runs under a watcher shell that stops it once this test process is gone:
        // the test harness has no hook at exit. fsync off: a throwaway cluster.
        // TCP only: a socket path under a long TMPDIR can pass the 107-byte limit.
        let postgres = format!(
            "{} -D {} -p {port} -c listen_addresses=127.0.0.1 -c unix_socket_directories='' \
             -c max_connections=500 -c fsync=off -c synchronous_commit=off \
             -c full_page_writes=off",
            bin.join("postgres").display(),
            data.display(),
        );
        // pg_ctl stops it (runuser would not pass a signal on).
        let owner = if is_root() {
            "runuser -u postgres -- "
        } else {
            ""
        };
        let watcher = format!(
            "cd {dir} || exit 1; {owner}{postgres} > {log} 2>&1 & \
             while kill -0 {parent} 2>/dev/null; do sleep 0.5; done; \
             {owner}{pg_ctl} -D {data} stop -m immediate > /dev/null 2>&1; wait; rm -rf {dir}",
            log = dir.join("server.log").display(),
            pg_ctl = bin.join("pg_ctl").display(),
            data = data.display(),
            dir = dir.display(),
            parent = std::process::id(),
        );
        // Never waited for: it outlives this process by design (init reaps it).
        #[allow(clippy::zombie_processes)]
        Command::new("sh")
            .args(["-c", &watcher])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let cluster = Cluster { bin, port };
        let deadline = Instant::now() + Duration::from_secs(30);
        while !cluster.is_ready() {
            assert!(
                Instant::now() < deadline,
                "the PostgreSQL test cluster did not come up on port {port}: {}",
                std::fs::read_to_string(dir.join("server.log")).unwrap_or_default()
            );
            std::thread::sleep(Duration::from_millis(100));
        }
        cluster
    }

    fn is_ready(&self) -> bool {
        Command::new(self.bin.join("pg_isready"))
            .args(["-q", "-h", "127.0.0.1", "-p", &self.port.to_string()])
            .status()
            .is_ok_and(|s| s.success())
    }

    fn create_database(&self) -> String {
        static NEXT: AtomicU32 = AtomicU32::new(0);
        let name = format!("test_{}", NEXT.fetch_add(1, Ordering::SeqCst));
        let created = Command::new(self.bin.join("createdb"))
            .args([
                "-h",
                "127.0.0.1",
                "-p",
                &self.port.to_string(),
                "-U",
                "postgres",
            ])
            .arg(&name)
            .output()
            .unwrap();
        assert!(
            created.status.success(),
            "createdb {name} failed: {}",
            String::from_utf8_lossy(&created.stderr)
        );
        format!("postgres://postgres@127.0.0.1:{}/{name}", self.port)
    }
}
