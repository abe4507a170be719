"""Real-time rehearsal: the controller in its own process, against a plant that keeps the clock.

protocol (the message format), clock (monotonic time, absolute-deadline sleeps), link / udp / shm
(transports), futex (the shared-memory wake-up), faults (injected delay, jitter, loss), watchdog,
settings (what a lab tunes), load (busy cores, --idle-poll), timing (the per-period record and its
figures), plant_loop (the plant's process), controller_process (the controller's process, usable
against a robot driver), rehearsal (both, written out as a run), figure. See docs/REALTIME.md.
"""
