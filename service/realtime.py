"""The daemon's request for a short CPU wake-up latency (Linux PM QoS), ``[daemon] cpu_latency_us``.

While a process holds ``/dev/cpu_dma_latency`` open with a value written to it, the kernel keeps every CPU out
of idle states whose exit latency exceeds that value (the kernel's PM QoS interface,
Documentation/power/pm_qos_interface.rst; what ``tuned``'s latency-performance profile and ``cyclictest`` do).
With 0 the idle loop polls instead of halting. In a virtual machine a halted vCPU is given back to the host,
and the daemon's next packet then finds its caches cold: on the two-core VM of docs/service.md §6 one
``Pipeline.step`` took 0.84 ms after 20 ms asleep without the request and 0.18-0.45 ms with it (0.13 ms back to
back). The cost is power (idle CPUs spin), so it is off unless configured.

The request lasts as long as the file stays open, and it ends when the daemon stops or dies (the kernel drops
it with the file). Opening the device needs root or a udev rule that grants access. Where it cannot be opened,
the daemon logs why and runs without the request.
"""

from __future__ import annotations

import os
import struct

#: The kernel's CPU latency QoS device (a 32-bit integer in microseconds is written to it).
DEVICE = "/dev/cpu_dma_latency"


class CpuLatencyRequest:
    """An open PM QoS request (module docstring); ``close`` ends it."""

    def __init__(self, fd: int, microseconds: int, device: str):
        self.fd, self.microseconds, self.device = fd, microseconds, device

    def close(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


def request_cpu_latency(microseconds: int, device: str | None = None) -> tuple[CpuLatencyRequest | None, str]:
    """Ask the kernel for at most ``microseconds`` of CPU wake-up latency while the returned request is open
    (on ``device``, default :data:`DEVICE`).

    Returns ``(request, "")`` on success, or ``(None, reason)`` with a one-line reason naming the device and
    what would fix it. Never raises for a missing device or a refused permission.
    """
    device = DEVICE if device is None else device
    try:
        fd = os.open(device, os.O_WRONLY | os.O_CLOEXEC)
    except FileNotFoundError:
        return None, f"{device} does not exist (not Linux, or a kernel without PM QoS)"
    except PermissionError:
        return None, (f"{device}: permission denied; run as root, or give the daemon's user write access "
                      "(a udev rule), or in a container pass the device (--device)")
    except OSError as exc:
        return None, f"{device}: {exc.strerror or exc}"
    try:
        os.write(fd, struct.pack("=i", int(microseconds)))
    except OSError as exc:
        os.close(fd)
        return None, f"{device}: writing {microseconds} us failed: {exc.strerror or exc}"
    return CpuLatencyRequest(fd, int(microseconds), device), ""
