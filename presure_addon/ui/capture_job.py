"""The work behind `presure.capture`, without bpy: one sweep, then its scan read for the import.

Like the other jobs (ui/jobs.py): the operator builds the settings on the main thread and hands
`capture(settings)` to a Job, which runs it on a worker thread; tests call these directly. The
sweep (device/sweep.py) writes its files and releases both ports on every way out, so this
module only turns its outcome into a result for Blender or a one-line error.
"""
import threading
from dataclasses import dataclass
from pathlib import Path

from ..core.errors import PresureError
from ..core.io import Scan
from ..device.pls import BAUD_CODES, FASTEST_RS232_BAUD, Timing
from ..device.servo import SERVO_KINDS, PulseMap, ServoSettings
from ..device.sweep import PanRange, SweepResult, SweepSettings, run_sweep
from . import jobs

AUTO_BAUD = "auto"  # find the scanner, then switch to the fastest RS-232 rate (as `capture --baud auto`)
BAUD_CHOICES = (AUTO_BAUD,) + tuple(str(rate) for rate in sorted(BAUD_CODES))
SWEEP_SHARE = 0.95  # of the progress bar; the rest is reading the scan back
SCAN_UNITS = "m"  # a capture writes metres: no guessing from the size of a (maybe small) sweep


class CaptureCancelled(PresureError):
    """The user stopped the sweep; the fans captured so far are in the partial files."""

    def __init__(self, port, result: SweepResult):
        self.port, self.result = str(port), result
        super().__init__(f"{self.port}: capture cancelled after {result.fans} of {result.fans_expected} fans; "
                         f"partial scan kept in {result.scan_path}")


@dataclass
class Captured:
    """What a complete sweep hands back to Blender."""

    result: SweepResult
    scan: Scan
    port: str


def sweep_settings(*, port, servo_port, output, baud=AUTO_BAUD, servo_kind="maestro", servo_channel=0,
                   pulse_min_us=1000.0, pulse_max_us=2000.0, settle_s=0.3, slew_deg_per_s=60.0,
                   pan_start=-90.0, pan_stop=90.0, pan_step=1.0, second_half=False,
                   timing: Timing = None) -> SweepSettings:
    """SweepSettings from the Capture panel's plain values; PresureError for a value that cannot work,
    so nothing is opened for a sweep that would fail at once."""
    port, servo_port, output = str(port).strip(), str(servo_port).strip(), str(output).strip()
    if not port:
        raise PresureError("No scanner port chosen (e.g. /dev/ttyUSB0 or COM3)")
    if not servo_port:
        raise PresureError("No servo port chosen (the Maestro's command port, e.g. /dev/ttyACM0)")
    if not output:
        raise PresureError("No output file chosen for the scan")
    if servo_kind not in SERVO_KINDS:
        raise PresureError(f"Unknown servo controller '{servo_kind}' (known: {', '.join(SERVO_KINDS)})")
    if str(baud) not in BAUD_CHOICES:
        raise PresureError(f"Baud '{baud}' is not one of {', '.join(BAUD_CHOICES)}")
    if pulse_min_us == pulse_max_us:
        raise PresureError("The servo pulses at -90 and +90 deg must differ")
    pan = PanRange(float(pan_start), float(pan_stop), float(pan_step))
    try:
        pan.angles()
    except ValueError as err:
        raise PresureError(str(err)) from None
    pulse = PulseMap(float(pulse_min_us), float(pulse_max_us))
    servo = ServoSettings(servo_kind, servo_port, int(servo_channel), pulse, float(settle_s), float(slew_deg_per_s))
    rate = FASTEST_RS232_BAUD if str(baud) == AUTO_BAUD else int(baud)
    return SweepSettings(port=port, servo=servo, output=Path(output), baud=rate, pan=pan,
                         second_half=bool(second_half), timing=timing or Timing())


def capture(settings: SweepSettings, cancel: threading.Event = None):
    """work(progress) running one sweep and reading its scan -> Captured.

    Stops between steps when `work.cancel` is set (the operator sets it on Esc) or when the Job's
    progress raises Cancelled, and then raises CaptureCancelled; a device failure raises the
    sweep's SweepFailed / DeviceError. Both name the port on one line; the partial files stay.
    """
    cancel = cancel if cancel is not None else threading.Event()

    def work(progress):
        def report(fraction, message):
            try:
                progress(fraction * SWEEP_SHARE, message)
            except jobs.Cancelled:  # the Job was cancelled: the sweep stops cleanly before its next step
                cancel.set()

        result = run_sweep(settings, report, cancel)
        if not result.complete:
            raise CaptureCancelled(settings.port, result)
        # The sweep is complete and saved: reading it back is not cancelled any more.
        scans = jobs.read_scans([result.scan_path], units=SCAN_UNITS)(lambda fraction, message="": None)
        return Captured(result, scans[0], settings.port)

    work.cancel = cancel
    return work
