//! The LIGGGHTS child process of the file side: its command line, start, liveness and CPU
//! time checks while we wait for it, the clear error when it fails, and its end (killed and
//! reaped on every exit path).

use super::pipes::io_err;
use super::{LiggghtsFiles, PID_FILE};
use crate::backends::liggghts::{LiggghtsError, RunFailure};
use std::fs::File;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

impl LiggghtsFiles {
    pub(super) fn command_line(&self) -> String {
        format!(
            "{} -in {} -log {}",
            self.exe.display(),
            self.input.display(),
            self.log.display()
        )
    }

    /// Starts `liggghts -in in.files` in the side's directory.
    pub(super) fn start(&mut self) -> Result<(), LiggghtsError> {
        let out = File::create(&self.screen).map_err(|e| io_err("creating", &self.screen, e))?;
        let err = out
            .try_clone()
            .map_err(|e| io_err("opening", &self.screen, e))?;
        let mut command = Command::new(&self.exe);
        command
            .arg("-in")
            .arg(&self.input)
            .arg("-log")
            .arg(&self.log)
            .current_dir(&self.dir)
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err);
        child_safety(&mut command);
        let child = command.spawn().map_err(|source| LiggghtsError::Spawn {
            command: self.command_line(),
            workdir: self.dir.clone(),
            source,
        })?;
        let pid = self.dir.join(PID_FILE);
        let written = std::fs::write(&pid, format!("{}\n", child.id()));
        self.child = Some(child);
        written.map_err(|e| io_err("writing", &pid, e))
    }

    /// The failure of a child that has exited (or was killed): its status, its own ERROR
    /// line and the end of its log.
    pub(super) fn failure(&self, status: String, why: &str) -> LiggghtsError {
        let log_text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let screen_text = std::fs::read_to_string(&self.screen).unwrap_or_default();
        let error_line = log_text
            .lines()
            .chain(screen_text.lines())
            .find(|l| l.trim_start().starts_with("ERROR"))
            .map(|l| l.trim().to_string());
        let (text, shown) = if log_text.is_empty() {
            (screen_text, self.screen.clone())
        } else {
            (log_text, self.log.clone())
        };
        let lines: Vec<&str> = text.lines().collect();
        let tail = lines[lines.len().saturating_sub(20)..].join("\n");
        LiggghtsError::Rejected(Box::new(RunFailure {
            command: self.command_line(),
            workdir: self.dir.clone(),
            status: format!("{status}; {why}, at DEM step {}", self.step),
            error_line,
            log: shown,
            log_tail: tail,
        }))
    }

    /// Checks that the child still runs; an exit before we are done is an error.
    pub(super) fn check_child(&mut self, waiting_for: &str) -> Result<(), LiggghtsError> {
        let Some(child) = self.child.as_mut() else {
            return Err(self.failure(
                "not running".into(),
                &format!("LIGGGHTS is gone while fluidize waits for {waiting_for}"),
            ));
        };
        match child.try_wait() {
            Ok(None) => Ok(()),
            Ok(Some(status)) => {
                self.child = None;
                // Its last words reach the log and screen files as it exits.
                Err(self.failure(
                    status.to_string(),
                    &format!("LIGGGHTS exited while fluidize waited for {waiting_for}"),
                ))
            }
            Err(e) => Err(io_err("watching the liggghts process", &self.dir, e)),
        }
    }

    /// One poll of a wait: every 16th poll checks the child and whether it is answering,
    /// then yields (first polls) or sleeps 50 µs, later 0.5 ms. "Not answering" is no
    /// CPU time used by LIGGGHTS for [`ANSWER_TIMEOUT`] while we wait for it (on Linux;
    /// elsewhere, or when /proc cannot be read, the wait itself is limited to that): a
    /// LIGGGHTS busy with a long interval of DEM steps is not cut short.
    pub(super) fn pause(
        &mut self,
        polls: &mut u32,
        since: &mut Instant,
        what: &str,
    ) -> Result<(), LiggghtsError> {
        *polls += 1;
        if *polls % 16 == 0 {
            self.check_child(what)?;
            let cpu = self.child.as_ref().and_then(|c| child_cpu_ticks(c.id()));
            if cpu.is_some() && cpu != self.last_cpu {
                self.last_cpu = cpu;
                *since = Instant::now();
            }
            if since.elapsed() > self.answer_timeout {
                let e = self.failure(
                    "still running, killed".into(),
                    &format!(
                        "LIGGGHTS stopped answering: no {what}, and no CPU time used, for {:.1} s",
                        self.answer_timeout.as_secs_f64()
                    ),
                );
                self.kill();
                return Err(e);
            }
        }
        if *polls < 64 {
            std::thread::yield_now();
        } else if *polls < 4096 {
            std::thread::sleep(Duration::from_micros(50));
        } else {
            std::thread::sleep(Duration::from_micros(500));
        }
        Ok(())
    }

    pub(super) fn kill(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }

    /// After the last exchange LIGGGHTS ends its run: wait for it to exit cleanly.
    pub(super) fn finish_child(&mut self) -> Result<(), LiggghtsError> {
        let (mut start, mut polls) = (Instant::now(), 0);
        while let Some(child) = self.child.as_mut() {
            match child.try_wait() {
                Ok(Some(status)) => {
                    self.child = None;
                    if !status.success() {
                        return Err(self
                            .failure(status.to_string(), "LIGGGHTS failed at the end of its run"));
                    }
                }
                Ok(None) => self.pause(&mut polls, &mut start, "LIGGGHTS to end its run")?,
                Err(e) => return Err(io_err("watching the liggghts process", &self.dir, e)),
            }
        }
        Ok(())
    }
}

/// The CPU time of a process ([`crate::backends::peer`], shared with the OpenFOAM side).
pub(super) use crate::backends::peer::cpu_ticks as child_cpu_ticks;

pub(super) use crate::backends::peer::child_safety;

impl Drop for LiggghtsFiles {
    /// Ends LIGGGHTS (when still running) and removes the named pipes: at the end of a run,
    /// a failure or an interrupt (left in the output directory, a pipe blocks whoever reads
    /// it, e.g. `grep -r`).
    fn drop(&mut self) {
        self.kill();
        let _ = std::fs::remove_dir_all(&self.coupling);
    }
}
