// The alarms table: one row per alarm (server/alarms/alarm.hpp), written again at each of its
// transitions; reads by id, the open ones (at start) and keyset pages filtered by state.
#include <charconv>
#include <string>

#include "server/store/run_store.hpp"
#include "server/store/store_detail.hpp"

namespace agv {

using namespace store_detail;

namespace {

constexpr EnumName<AlarmFilter> kAlarmFilterNames[] = {{AlarmFilter::any, "any"},
                                                       {AlarmFilter::active, "active"},
                                                       {AlarmFilter::acknowledged, "acknowledged"},
                                                       {AlarmFilter::cleared, "cleared"},
                                                       {AlarmFilter::open, "open"}};

constexpr const char* kAlarmColumns =
    "id, kind, severity, run_id, vehicle_id, message, raised_at_ms, state, acknowledged_by, "
    "acknowledged_at_ms, cleared_at_ms";

// The states a filter shows, as an SQL condition on `state`.
const char* filter_sql(AlarmFilter f) {
  switch (f) {
    case AlarmFilter::active:
      return "state = 'active'";
    case AlarmFilter::acknowledged:
      return "state = 'acknowledged'";
    case AlarmFilter::cleared:
      return "state IN ('cleared_unacknowledged', 'cleared')";
    case AlarmFilter::open:
      return "state != 'cleared'";
    case AlarmFilter::any:
      break;
  }
  return "1";
}

AlarmRecord read_alarm(const SQLite::Statement& st) {
  AlarmRecord a;
  a.id = st.getColumn(0).getInt64();
  // A kind this binary does not know (a newer one wrote it) reads as store_error, not dropped.
  a.kind = parse_alarm_kind(st.getColumn(1).getString()).value_or(AlarmKind::store_error);
  a.severity = severity_of(a.kind);
  for (const auto& s : kAlarmSeverityNames)
    if (st.getColumn(2).getString() == s.name) a.severity = s.value;
  a.source.run_id = opt_text(st, 3).value_or("");
  a.source.vehicle_id = opt_text(st, 4).value_or("");
  a.message = st.getColumn(5).getString();
  a.raised_at_ms = st.getColumn(6).getInt64();
  a.state = parse_alarm_state(st.getColumn(7).getString()).value_or(AlarmState::cleared);
  a.acknowledged_by = opt_text(st, 8);
  a.acknowledged_at_ms = opt_int64(st, 9);
  a.cleared_at_ms = opt_int64(st, 10);
  return a;
}

std::optional<std::string> null_if_empty(const std::string& s) {
  if (s.empty()) return std::nullopt;
  return s;
}

}  // namespace

std::optional<AlarmFilter> parse_alarm_filter(std::string_view s) {
  return enum_parse(kAlarmFilterNames, s);
}

bool RunStore::save_alarm(const AlarmRecord& a) {
  return guarded("save_alarm", false, [&] {
    std::lock_guard lock(mutex_);
    exec(*db_,
         std::string("INSERT OR REPLACE INTO alarms (") + kAlarmColumns +
             ") VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
         a.id, to_string(a.kind), to_string(a.severity), null_if_empty(a.source.run_id),
         null_if_empty(a.source.vehicle_id), a.message, a.raised_at_ms, to_string(a.state),
         a.acknowledged_by, a.acknowledged_at_ms, a.cleared_at_ms);
    return true;
  });
}

std::optional<AlarmRecord> RunStore::get_alarm(std::int64_t id) {
  return guarded("get_alarm", std::optional<AlarmRecord>{}, [&]() -> std::optional<AlarmRecord> {
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_,
                         std::string("SELECT ") + kAlarmColumns + " FROM alarms WHERE id = ?");
    st.bind(1, static_cast<std::int64_t>(id));
    if (!st.executeStep()) return std::nullopt;
    return read_alarm(st);
  });
}

std::vector<AlarmRecord> RunStore::open_alarms() {
  return guarded("open_alarms", std::vector<AlarmRecord>{}, [&] {
    std::lock_guard lock(mutex_);
    return select_all(*db_,
                      std::string("SELECT ") + kAlarmColumns + " FROM alarms WHERE " +
                          filter_sql(AlarmFilter::open) + " ORDER BY id",
                      read_alarm);
  });
}

std::int64_t RunStore::max_alarm_id() {
  return guarded("max_alarm_id", std::int64_t{-1}, [&] {
    std::lock_guard lock(mutex_);
    return db_->execAndGet("SELECT coalesce(max(id), 0) FROM alarms").getInt64();
  });
}

Result<AlarmPage> RunStore::list_alarms(int page_size, const std::string& page_token,
                                        AlarmFilter filter) {
  // The token is the id of the last alarm of the previous page, in decimal.
  std::int64_t before = 0;
  if (!page_token.empty()) {
    const char* end = page_token.data() + page_token.size();
    auto [p, ec] = std::from_chars(page_token.data(), end, before);
    if (ec != std::errc() || p != end || before <= 0) return store_detail::bad_page_token();
  }
  const int n = clamp_page(page_size);
  return guarded<Result<AlarmPage>>("list_alarms", store_detail::database_error(), [&] {
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_, std::string("SELECT ") + kAlarmColumns + " FROM alarms WHERE " +
                                   filter_sql(filter) +
                                   " AND (?1 = 0 OR id < ?1) ORDER BY id DESC "
                                   "LIMIT ?2");
    st.bind(1, before);
    st.bind(2, n + 1);
    AlarmPage page;
    while (st.executeStep()) page.alarms.push_back(read_alarm(st));
    if (page.alarms.size() > static_cast<std::size_t>(n)) {
      page.alarms.pop_back();
      page.next_page_token = std::to_string(page.alarms.back().id);
    }
    return page;
  });
}

}  // namespace agv
