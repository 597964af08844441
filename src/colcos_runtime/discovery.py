"""``colcos-discovery-server``: a Fast DDS discovery server on loopback, for more than about
30 processes on one host without multicast.

In the ``LOCALHOST`` discovery range rmw_fastrtps finds peers by unicast to a fixed list
of 32 port pairs, so a deployment of more than about 30 robot processes does not start
(bench/README.md). A discovery server lifts that limit and keeps every packet on loopback:
each participant started with ``ROS_DISCOVERY_SERVER=127.0.0.1:PORT`` sends its discovery
data to this one process only, and learns from it just the endpoints it matches. Start it
with ``deploy.sh --discovery-server`` (which also sets the variable for the arena, the
robots and the recorder), or by hand: ``colcos-discovery-server &`` and
``export ROS_DISCOVERY_SERVER=$(colcos-discovery-server --address)``.

The port is ``11811 + ROS_DOMAIN_ID`` (11811 is Fast DDS's default), so deployments in
different domains on one host keep apart. The server is Fast DDS server 0 (the GUID prefix
``ROS_DISCOVERY_SERVER`` names by the address's position), and it binds UDP on 127.0.0.1
only.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from colcos_runtime import dds

if TYPE_CHECKING:
    from rclpy.node import Node

BASE_PORT = 11811
SERVER_PREFIX = "44.53.00.5f.45.50.52.4f.53.49.4d.41"  # server id 0 (third byte)
ADDRESS_ENV = "ROS_DISCOVERY_SERVER"
NODE = "discovery_server"


class PortInUseError(RuntimeError):
    """The server's participant could not be created (its port is taken)."""


def port(environ: Mapping[str, str] = os.environ) -> int:
    """The server's UDP port: 11811 + ROS_DOMAIN_ID (0 when unset)."""
    raw = environ.get("ROS_DOMAIN_ID", "") or "0"
    try:
        domain = int(raw)
    except ValueError:
        domain = -1  # refused below, with the value
    if not 0 <= domain <= 232:
        raise ValueError(f"ROS_DOMAIN_ID = {raw!r}: expected an integer 0 .. 232")
    return BASE_PORT + domain


def address(server_port: int) -> str:
    """The value of ``ROS_DISCOVERY_SERVER`` for a server on ``server_port``."""
    return f"127.0.0.1:{server_port}"


def server_profile(server_port: int) -> str:
    """Fast DDS XML: the default participant is discovery server 0 on 127.0.0.1, UDP on
    loopback only, with colcos' writer and reader settings (``fastdds.xml``)."""
    colcos = dds.PROFILE.read_text(encoding="utf-8")
    body = colcos[colcos.index("<data_writer"):colcos.rindex("</profiles>")]
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>colcos_loopback_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="colcos_discovery_server" is_default_profile="true">
    <rtps>
      <prefix>{SERVER_PREFIX}</prefix>
      <userTransports><transport_id>colcos_loopback_udp</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <discovery_config>
          <discoveryProtocol>SERVER</discoveryProtocol>
        </discovery_config>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address><port>{server_port}</port></udpv4></locator>
        </metatrafficUnicastLocatorList>
      </builtin>
    </rtps>
  </participant>
  {body.strip()}
</profiles>
"""


def main(argv: list[str] | None = None) -> int:
    from colcos_runtime.rosmain import spin_node

    argv = list(sys.argv if argv is None else argv)
    parser = argparse.ArgumentParser(prog="colcos-discovery-server",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--address", action="store_true",
                        help="print the ROS_DISCOVERY_SERVER value for this domain and exit")
    args = parser.parse_args(argv[1:])
    try:
        server_port = port()
    except ValueError as err:
        print(f"colcos-discovery-server: {err}", file=sys.stderr)
        return 2
    if args.address:
        print(address(server_port))
        return 0
    with tempfile.TemporaryDirectory(prefix="colcos-discovery-") as tmp:
        profile = Path(tmp) / "server.xml"
        profile.write_text(server_profile(server_port), encoding="utf-8")
        os.environ[dds.PROFILE_ENV] = str(profile)  # this process only: it is the server
        os.environ.pop(ADDRESS_ENV, None)  # a server is not a client of itself
        # rmw_fastrtps's LOCALHOST range would replace the profile's transports with its
        # own, and the server then cannot bind its port. In the SUBNET range rmw leaves
        # them: UDP on 127.0.0.1 only, no multicast (a server discovers by unicast).
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"

        def make() -> Node:
            from rclpy.impl.implementation_singleton import rclpy_implementation
            from rclpy.node import Node

            try:
                node = Node(NODE)
            except rclpy_implementation.RCLError as err:  # Fast DDS could not bind the port
                raise PortInUseError(
                    f"cannot serve discovery on {address(server_port)}: is another "
                    "discovery server running in this ROS_DOMAIN_ID? (Fast DDS: "
                    f"{str(err).splitlines()[0]})") from err
            node.get_logger().info(f"discovery server listening on {address(server_port)}")
            return node

        return spin_node("colcos-discovery-server", make, [argv[0]], fatal=(PortInUseError,),
                         fatal_code=1)


if __name__ == "__main__":
    sys.exit(main())
