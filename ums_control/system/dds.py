"""The Fast DDS settings of every node of a run: the discovery profile, the recorder's transport.

:data:`DISCOVERY_PROFILE_XML` (written into a run's work directory as
:data:`DISCOVERY_PROFILE_NAME`, given to every node through :data:`DISCOVERY_ENV_VAR`)
sets :data:`PARTICIPANT_LEASE`, :data:`DISCOVERY_ANNOUNCEMENTS` and
:data:`WRITER_HEARTBEAT`; :data:`RECORDER_ENV` keeps the recorder on UDP. Each value
says what it fixed and how it was measured. No rclpy import here.
"""

from __future__ import annotations

RECORDER_ENV: tuple[tuple[str, str], ...] = (("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4"),)
"""Environment of the recorder process: Fast DDS over UDP loopback only, so the loop's
writers reach it by UDP while the loop nodes keep shared memory among themselves.
Why: with the loop history at 1000 and the recorder stopped (SIGSTOP) in a lock-step
run, one hand-run trial each on shared memory lost 8 ground-truth samples in a 0.8 s
stall, and in a 2 s stall ~940 samples per plant topic plus every controller message
after it (the writers gave the reader's shared-memory port up); over UDP the 2 s
stall lost only what the history could not hold. With :data:`LOOP_QOS_DEPTH` 5000
neither transport has lost a message in the ``stall`` part of ``ums-control
benchmark --load`` (README load table). The CPU per message is the same for both
transports. A ``FASTDDS_BUILTIN_TRANSPORTS`` already in the environment wins."""
DISCOVERY_ENV_VAR = "FASTRTPS_DEFAULT_PROFILES_FILE"
"""The variable Fast DDS 2.x (Jazzy's) reads its default XML profiles from."""
DISCOVERY_PROFILE_NAME = "fastdds_discovery.xml"
"""File name of :data:`DISCOVERY_PROFILE_XML` in a run's work directory."""
DISCOVERY_ANNOUNCEMENTS = (40, 0.1)
"""Initial participant announcements of every node of a run: (count, period [s]).

Fast DDS' default is 5 every 0.1 s, then one every 3 s. The recorder runs on UDP only
(:data:`RECORDER_ENV`) and the loop nodes on shared memory and UDP; between two such
participants a node created after the other's first 0.5 s matched only at the other's
next 3 s announcement (hand-run pairs of processes, one UDP-only, created 0.5-2 s
apart: matched 1.3-3.0 s after the later one was created; with the same transports on
both, or created at once, within 0.03 s). With 40 announcements (4 s) every pair
created within 4 s of each other matched within 0.03 s in the same trials. Only the
start-up is affected: afterwards the participants announce every 3 s as before."""
PARTICIPANT_LEASE = 120.0
"""Participant lease duration [s] of every node of a run (Fast DDS' default is 20 s).

A participant that sends nothing for its lease is dropped by its peers: a reliable
writer forgets the dropped reader with everything it had not acknowledged, matches it
again when it is heard from, and, the topics being volatile, sends it only what comes
after. That was the recorder stall that lost exactly the stall on one topic or all
(``test_a_stalled_recorder_loses_nothing``, a stall of 1,800 lock-step samples): on a
loaded machine those samples took more than 20 s of wall time. Measured (real time at
100 Hz, recorder stopped with SIGSTOP, one hand-run trial each, load ~8): a 10 s stall
lost nothing, a 25 s stall lost exactly the stall on every topic (2,473 samples, no
unmatched event at the recorder's readers: the writers had dropped it), the same 25 s
stall with a 60 s lease nothing. The cost: a killed node stays in its peers' graph for
this long (a dead reader of a reliable writer is harmless there: the history is
keep-last and the writer does not block)."""
WRITER_HEARTBEAT = 0.1
"""Heartbeat period [s] of every reliable writer of a run (Fast DDS' default is 3 s).

A reader that fell behind (the recorder stopped, or starved on a loaded machine) asks for
what it missed only when a heartbeat comes, and a writer repeats at most what its socket
buffers take per round: at 3 s a round, a recorder stalled across the end of a 4 s
lock-step run lost the ~2,000 samples of ``joint_states/estimate`` and
``controller/status`` it missed, because the observer and controller waited 3.5 s for
acknowledgements as they stopped (``test_a_recorder_stalled_at_the_end_loses_nothing``).
Ten heartbeats a second cost a few small packets per writer and second."""
DISCOVERY_PROFILE_XML = f"""<?xml version="1.0" encoding="UTF-8" ?>
<!-- ums_control: the default participant profile of the nodes of one run
     (ums_control.system.nodes.PARTICIPANT_LEASE, DISCOVERY_ANNOUNCEMENTS). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="ums_control_run" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>{round(PARTICIPANT_LEASE)}</sec></leaseDuration>
          <initialAnnouncements>
            <count>{DISCOVERY_ANNOUNCEMENTS[0]}</count>
            <period><nanosec>{round(DISCOVERY_ANNOUNCEMENTS[1] * 1e9)}</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="ums_control_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>{int(WRITER_HEARTBEAT)}</sec>
        <nanosec>{round((WRITER_HEARTBEAT - int(WRITER_HEARTBEAT)) * 1e9)}</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
"""
"""Fast DDS XML of :data:`PARTICIPANT_LEASE`, :data:`DISCOVERY_ANNOUNCEMENTS` and
:data:`WRITER_HEARTBEAT`, given to
every node of a run through :data:`DISCOVERY_ENV_VAR` (a profiles file already set in the
environment wins)."""
