"""Capture from a real SICK PLS 101 on a servo, and a simulator of that rig (docs/capture.md).

errors       DeviceError (port: what failed) and SweepFailed
port         opening serial ports; OS serial failures as DeviceErrors
telegram     framing and CRC of SICK telegrams (pure bytes, no I/O)
measurement  measured-value telegrams (B0h): value words, flags, error codes, beam angles
pls          the host side of the PLS protocol on a pyserial port
servo        the servo interface and the Pololu Maestro (compact protocol)
scanfile     the SICK ASCII scan and raw polar log a sweep writes; re-conversion
sweep        one sweep: step the servo, take a fan per step, write the files
ranges       ranges for the simulator, ray-cast from a room of core.simulate
carmen       ranges for the simulator, replayed from real CARMEN FLASER scans
faults       faults the simulator injects
simulator    the PLS and the Maestro served on pseudo-terminals
rehearsal    a simulated room captured end to end through the simulator
cli          the 'capture', 'simulate-device' and 'reconvert-scan' subcommands
"""
