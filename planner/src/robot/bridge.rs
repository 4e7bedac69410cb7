//! The bridge process: started by ivntr, spoken to over its stdin and stdout, given a deadline
//! for every answer and killed when it misses one. Every request and response is appended to
//! the JSON-lines log as it happens, so a crash leaves the log complete up to it.

use super::wire::{PROTOCOL, RobotFault};
use serde_json::{Map, Value, json};
use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

/// How to start a bridge: the program, its arguments and extra environment.
#[derive(Clone, Debug)]
pub struct BridgeCommand {
    /// The program (`python3`).
    pub program: String,
    /// Its arguments (`-m ivntr_bridge`).
    pub args: Vec<String>,
    /// Extra environment variables (`PYTHONPATH`).
    pub env: Vec<(String, String)>,
}

/// How long a bridge has after SIGTERM to stop the robot and exit before SIGKILL.
const TERM_GRACE: Duration = Duration::from_secs(5);

/// How long a bridge has to exit after `shutdown` before it is killed.
const SHUTDOWN_GRACE: Duration = Duration::from_secs(30);

/// A running bridge.
pub struct Bridge {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<std::io::Result<String>>,
    next_id: u64,
    log: Option<std::fs::File>,
    started: Instant,
    /// Set once the bridge is gone (exited, killed or shut down): nothing more is sent.
    closed: bool,
}

impl Bridge {
    /// Starts the bridge; `log` receives one JSON line per request, response and event.
    pub fn spawn(cmd: &BridgeCommand, log: Option<std::fs::File>) -> Result<Bridge, RobotFault> {
        let mut command = Command::new(&cmd.program);
        command
            .args(&cmd.args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        for (k, v) in &cmd.env {
            command.env(k, v);
        }
        let mut child = command.spawn().map_err(|e| {
            RobotFault::new(
                "bridge_start",
                format!("could not start the bridge `{}`: {e}", cmd.program),
            )
        })?;
        let stdin = child.stdin.take();
        let stdout = child.stdout.take().expect("stdout is piped");
        let (tx, rx) = channel();
        // A thread of its own reads the bridge's lines, so that a bridge that hangs cannot
        // hang ivntr: the request side waits on the channel with a deadline.
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let end = line.is_err();
                if tx.send(line).is_err() || end {
                    break;
                }
            }
        });
        Ok(Bridge {
            child,
            stdin,
            lines: rx,
            next_id: 1,
            log,
            started: Instant::now(),
            closed: false,
        })
    }

    /// Appends an event to the log.
    pub fn note(&mut self, kind: &str, body: Value) {
        if let Some(f) = &mut self.log {
            let line = json!({
                "t": (self.started.elapsed().as_secs_f64() * 1000.0).round() / 1000.0,
                "kind": kind,
                "body": body,
            });
            // A log that cannot be written must not stop a robot mid-motion; the command's
            // own outcome decides.
            let _ = writeln!(f, "{line}");
            let _ = f.flush();
        }
    }

    /// Sends `op` with `fields` and waits up to `deadline` for its answer. A bridge that does
    /// not answer in time is killed; one that exits is reported with its status.
    pub fn request(
        &mut self,
        op: &str,
        fields: Map<String, Value>,
        deadline: Duration,
    ) -> Result<Map<String, Value>, RobotFault> {
        if self.closed {
            return Err(RobotFault::new(
                "bridge_exited",
                "the bridge is no longer running",
            ));
        }
        let id = self.next_id;
        self.next_id += 1;
        let mut req = Map::new();
        req.insert("id".into(), id.into());
        req.insert("op".into(), op.into());
        req.extend(fields);
        let line = Value::Object(req);
        self.note("request", line.clone());
        let sent = match &mut self.stdin {
            Some(w) => writeln!(w, "{line}").and_then(|_| w.flush()),
            None => Err(std::io::Error::other("stdin closed")),
        };
        if sent.is_err() {
            return Err(self.exited("while a request was sent"));
        }
        match self.lines.recv_timeout(deadline) {
            Ok(Ok(text)) => {
                let value: Value = match serde_json::from_str(&text) {
                    Ok(v) => v,
                    Err(_) => {
                        self.note("unparsed", Value::String(text.clone()));
                        self.kill();
                        return Err(RobotFault::new(
                            "bridge_protocol",
                            format!("the bridge wrote a line that is not JSON: {text:.200}"),
                        ));
                    }
                };
                self.note("response", value.clone());
                let Value::Object(m) = value else {
                    self.kill();
                    return Err(RobotFault::new(
                        "bridge_protocol",
                        "the bridge answered with something other than a JSON object",
                    ));
                };
                if m.get("id").and_then(Value::as_u64) != Some(id) {
                    self.kill();
                    return Err(RobotFault::new(
                        "bridge_protocol",
                        format!(
                            "the bridge answered request {id} with id {}",
                            m.get("id").cloned().unwrap_or(Value::Null)
                        ),
                    ));
                }
                if m.get("ok").and_then(Value::as_bool) == Some(true) {
                    return Ok(m);
                }
                let err = m.get("error");
                let field = |k: &str| {
                    err.and_then(|e| e.get(k))
                        .and_then(Value::as_str)
                        .unwrap_or("")
                        .to_string()
                };
                let code = field("code");
                Err(RobotFault {
                    code: if code.is_empty() {
                        "bridge_protocol".into()
                    } else {
                        code
                    },
                    message: field("message"),
                })
            }
            Ok(Err(_)) | Err(RecvTimeoutError::Disconnected) => {
                Err(self.exited(&format!("before answering `{op}`")))
            }
            Err(RecvTimeoutError::Timeout) => {
                self.note("timeout", json!({ "op": op, "id": id }));
                self.kill();
                Err(RobotFault::new(
                    "bridge_timeout",
                    format!(
                        "the bridge did not answer `{op}` within {:.1} s; it was stopped",
                        deadline.as_secs_f64()
                    ),
                ))
            }
        }
    }

    /// Says hello: checks the protocol version and hands over the robot's configuration.
    pub fn hello(
        &mut self,
        robot: &str,
        live: bool,
        config: Value,
        deadline: Duration,
    ) -> Result<(), RobotFault> {
        let mut m = Map::new();
        m.insert("protocol".into(), PROTOCOL.into());
        m.insert("robot".into(), robot.into());
        m.insert("live".into(), live.into());
        m.insert("config".into(), config);
        let answer = self.request("hello", m, deadline)?;
        match answer.get("protocol").and_then(Value::as_str) {
            Some(PROTOCOL) => Ok(()),
            other => {
                self.kill();
                Err(RobotFault::new(
                    "bridge_protocol",
                    format!("the bridge speaks {other:?}, ivntr speaks {PROTOCOL}"),
                ))
            }
        }
    }

    /// Asks the bridge to bring the robot to a safe stop (power off, lease returned) and exit;
    /// kills it if it has not exited after a grace period. Safe to call more than once.
    pub fn shutdown(&mut self) {
        if self.closed {
            return;
        }
        let _ = self.request("shutdown", Map::new(), SHUTDOWN_GRACE);
        // Closing stdin is the bridge's other signal to stop, for one that did not answer.
        self.stdin = None;
        let until = Instant::now() + SHUTDOWN_GRACE;
        while Instant::now() < until {
            if let Ok(Some(status)) = self.child.try_wait() {
                self.note("exited", json!({ "status": status.code() }));
                self.closed = true;
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        self.kill();
    }

    fn exited(&mut self, when: &str) -> RobotFault {
        // Give a dying process a moment to be reaped, for its status.
        let until = Instant::now() + Duration::from_secs(2);
        let mut status = None;
        while Instant::now() < until {
            if let Ok(Some(s)) = self.child.try_wait() {
                status = Some(s);
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        self.closed = true;
        self.stdin = None;
        let code = status.and_then(|s| s.code());
        self.note("exited", json!({ "status": code }));
        if status.is_none() {
            self.kill();
        }
        RobotFault::new(
            "bridge_exited",
            format!(
                "the bridge exited {when} ({})",
                match code {
                    Some(c) => format!("status {c}"),
                    None => "no status".into(),
                }
            ),
        )
    }

    /// Stops a bridge that missed a deadline: SIGTERM first, so that it can still bring the
    /// robot to a safe stop and return the lease, then SIGKILL after [`TERM_GRACE`].
    fn kill(&mut self) {
        self.stdin = None;
        #[cfg(unix)]
        {
            // SAFETY: kill(2) on our own child's pid, which has not been reaped yet (a reaped
            // child is `Some` from try_wait, and then nothing is sent).
            if let Ok(None) = self.child.try_wait()
                && let Ok(pid) = i32::try_from(self.child.id())
            {
                unsafe {
                    libc::kill(pid, libc::SIGTERM);
                }
                let until = Instant::now() + TERM_GRACE;
                while Instant::now() < until {
                    if let Ok(Some(_)) = self.child.try_wait() {
                        break;
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        self.closed = true;
        self.note("killed", Value::Null);
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        // Every way out of ivntr passes here: the bridge is asked to stop the robot, then
        // killed if it does not exit.
        self.shutdown();
    }
}
