#!/usr/bin/python3
"""A PT emulator on pymodbus 3.0.0 (Debian python3-pymodbus): a Modbus peer the project did not
write, for the poller tests (drivers/pt/README.md "Testing without hardware"). Run with /usr/bin/python3.

Register layout (PDU addresses, the project's default map): holding 0-1 pan int32 in 0.01 deg
ABCD, wrapped into [0, 360); 2-3 tilt int32 0.01 deg; 4 status (bit 0 moving). The values are
computed from CLOCK_MONOTONIC at the moment pymodbus reads the block, so they are the analytic
trajectory at reply time:
    s = (t - T0) seconds
    pan(s)  = (PAN0 + RATE * s) mod 360
    tilt(s) = triangle wave between -AMP and +AMP at RATE deg/s, starting at TILT0 going up
Prints "PORT <port> T0 <t0_ns>" (TCP) or "RTU <device> T0 <t0_ns>" once serving, then runs
until SIGTERM.
"""
import argparse
import asyncio
import math
import signal
import struct
import sys
import time

from pymodbus.datastore import ModbusSequentialDataBlock, ModbusServerContext, ModbusSlaveContext
from pymodbus.server.async_io import ModbusSerialServer, ModbusTcpServer
from pymodbus.transaction import ModbusRtuFramer


def triangle(s, start, amp, rate):
    period = 4.0 * amp / rate
    # Phase of `start` on the rising edge from -amp to +amp.
    phase = (start + amp) / rate
    u = math.fmod(s + phase, period)
    half = period / 2.0
    return -amp + rate * u if u < half else amp - rate * (u - half)


class LiveBlock(ModbusSequentialDataBlock):
    """Holding registers whose pan/tilt words follow the analytic trajectory."""

    def __init__(self, args, t0_ns):
        # Block at 1 with zero_mode left off: PDU address a is values[a] (drivers/pt/README.md "Testing without hardware").
        super().__init__(1, [0] * 32)
        self.args = args
        self.t0_ns = t0_ns

    def getValues(self, address, count=1):  # noqa: N802 (pymodbus API name)
        s = (time.monotonic_ns() - self.t0_ns) * 1e-9
        pan = math.fmod(self.args.pan0 + self.args.rate * s, 360.0)
        tilt = triangle(s, self.args.tilt0, self.args.amp, self.args.rate)
        words = struct.unpack(">4H", struct.pack(">ii", round(pan * 100.0), round(tilt * 100.0)))
        self.values[0:4] = list(words)
        self.values[4] = 1  # moving
        return super().getValues(address, count)


async def main():
    p = argparse.ArgumentParser()
    p.add_argument("--port", type=int, default=0)
    p.add_argument("--serial", default="")
    p.add_argument("--baud", type=int, default=19200)
    p.add_argument("--pan0", type=float, default=355.0)
    p.add_argument("--tilt0", type=float, default=-10.0)
    p.add_argument("--amp", type=float, default=30.0)
    p.add_argument("--rate", type=float, default=8.0)
    args = p.parse_args()

    t0_ns = time.monotonic_ns()
    slave = ModbusSlaveContext(hr=LiveBlock(args, t0_ns))
    context = ModbusServerContext(slaves=slave, single=True)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    loop.add_signal_handler(signal.SIGTERM, stop.set)
    loop.add_signal_handler(signal.SIGINT, stop.set)

    if args.serial:
        server = ModbusSerialServer(context, framer=ModbusRtuFramer, port=args.serial,
                                    baudrate=args.baud, bytesize=8, parity="N", stopbits=1)
        await server.start()
        print(f"RTU {args.serial} T0 {t0_ns}", flush=True)
        await stop.wait()
        await server.shutdown()
    else:
        server = ModbusTcpServer(context, address=("127.0.0.1", args.port),
                                 allow_reuse_address=True)
        task = asyncio.create_task(server.serve_forever())
        await server.serving
        port = server.server.sockets[0].getsockname()[1]
        print(f"PORT {port} T0 {t0_ns}", flush=True)
        await stop.wait()
        await server.server_close()
        task.cancel()


if __name__ == "__main__":
    asyncio.run(main())
    sys.exit(0)
