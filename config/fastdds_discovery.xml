<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The Fast DDS profile of the suite's own graphs (the main job, its nodes, the tests):
  every participant announces itself every 0.25 s instead of Fast DDS's 3 s.
  When several processes start at once, a participant often misses the others' first
  announcements and is discovered only at the next periodic one: the main job printed
  "nodes up" about 3.8 s after its run folder, 1.3-1.5 s with this profile (measured
  2026-12-20, impact_bringup/discovery_profile.py). Only the announcement period is set;
  every other setting stays Fast DDS's and rmw_fastrtps's default (the lease, 20 s, too).
  Set FASTRTPS_DEFAULT_PROFILES_FILE (Fast DDS 2) or FASTDDS_DEFAULT_PROFILES_FILE (Fast
  DDS 3) yourself to use a profile of your own instead.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="impact_suite_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
