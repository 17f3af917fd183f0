<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile used by the orchestrator (FASTDDS_DEFAULT_PROFILES_FILE) unless the user sets
     their own: frequent initial discovery announcements, so a cold-started graph matches in
     tens of milliseconds instead of the default's occasional ~2.6 s.  They last 5 s (200 x 25 ms):
     the node processes start up to a few seconds apart, and a participant whose burst had ended
     before a peer appeared was found only at its next periodic announcement (3 s later; with a
     0.5 s burst every multi-process graph took ~3.9 s to be ready, measured here). -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="spacecraft_nodes_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>200</count>
              <period>
                <sec>0</sec>
                <nanosec>25000000</nanosec>
              </period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
