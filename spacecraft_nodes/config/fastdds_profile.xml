<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile used by the orchestrator (FASTDDS_DEFAULT_PROFILES_FILE) unless the user sets
     their own: frequent initial discovery announcements, so a cold-started graph matches in
     tens of milliseconds instead of the default's occasional ~2.6 s. -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="spacecraft_nodes_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>20</count>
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
