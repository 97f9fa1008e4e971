"""How quickly a by-hand verb hears the graph that ``gimbal-ws up`` started (issue 13).

A fresh participant (every ``gimbal-ws topic``/``node``/``param`` call) learns of an existing one
when that one next announces itself, and Fast DDS announces every 3 s by default: the remote
participants do not answer a newcomer's announcement at once. Measured against a 1 kHz ``up`` graph
(4 nodes) at load 8-10 on the 2-core machine, a probe took 0.7-3.6 s (median 2.5 s) to see all four
nodes; with the nodes announcing every ANNOUNCEMENT_PERIOD_S, 0.2-1.1 s (median 0.7 s). The cost is
one small UDP datagram per participant per period.

``up`` therefore starts its processes with a Fast DDS profile that shortens the announcement
period, unless the user gave a profile of their own (``FASTRTPS_DEFAULT_PROFILES_FILE``): theirs
wins. Nodes started any other way announce at Fast DDS's default and take longer to be listed (the
list verbs' ``--spin-time``).
"""

from __future__ import annotations

from pathlib import Path

ANNOUNCEMENT_PERIOD_S = 0.3
PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"


def profile_xml(period_s: float = ANNOUNCEMENT_PERIOD_S) -> str:
    """A Fast DDS profile whose default participant announces itself every ``period_s``."""
    sec = int(period_s)
    nanosec = round((period_s - sec) * 1e9)
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<!-- Written by gimbal-ws up (gimbal_ws/live/discovery.py): announce every {period_s:g} s, so that
     the by-hand verbs, each a fresh participant, hear this graph quickly. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="gimbal_ws_up" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement><sec>{sec}</sec><nanosec>{nanosec}</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
"""


def environment(env: dict[str, str], directory: Path) -> dict[str, str]:
    """``env`` with the quick-announcement profile (written into ``directory``) unless it already
    names a profile of its own."""
    if env.get(PROFILE_ENV):
        return env
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / "fastdds_discovery.xml"
    path.write_text(profile_xml())
    return {**env, PROFILE_ENV: str(path.resolve())}
