# manager.sh: a systemd manager for the services of the vcan guest's tests (POSIX sh,
# busybox ash), sourced after tests/vcan_faults/lib.sh (say, fail, fault_now):
#   . "$DELTA_SOURCE_DIR/tests/vcan_systemd/manager.sh"
#   mgr_prepare RUNTIME_DIR   what a machine booted with systemd has and the guest has not
#   mgr_start UNIT            root's systemd USER manager, up; its notify socket opened to
#                             the service's user; UNIT loaded (or mgr_start returns 1)
#   mgr_stop                  the unit stopped, then the manager; its log to manager.log
#   mgr_cleanup               mgr_stop if not done, and everything mgr_prepare made undone
#   sctl ARGS                 systemctl --user;  prop NAME: a property of $MGR_UNIT
#   prop_us NAME              a timestamp property in seconds since the epoch (us)
#   wait_active N S           until active with NRestarts=N, at most S s
#   wait_gone S               until inactive or failed, at most S s
#   show_unit, mlog           the unit's state in one line; the manager's log to manager.log
#
# The guest's PID 1 is busybox: a user manager needs only /run/systemd/system (its
# "booted with systemd" check), a cgroup2 hierarchy and $XDG_RUNTIME_DIR. A user manager
# running as root applies all of a unit's hardening (User= and its capabilities included)
# once the guest has the rest of what a systemd machine has, set up by mgr_prepare, each
# item with the reason. The manager's runtime folder: a folder of the test's (the unit's
# RuntimeDirectory= is then below it), or /run itself, where the manager keeps its sockets
# and RuntimeDirectory= paths where a system manager has them (/run/systemd/notify,
# /run/delta-ct/ROBOT).
MGR_PID='' MGR_UNIT='' MGR_DEVKMSG='' MOUNTED_CG='' MOUNTED_INACC='' MADE_PASSWD='' MOUNTED_RUN=''
MGR_SYSTEMD=/lib/systemd/systemd

mgr_prepare() {
  export XDG_RUNTIME_DIR=$1
  # /run a tmpfs of its own, as on every systemd machine: with ProtectKernelTunables= (which
  # implies MountAPIVFS=) a /run that is no mount point is not the host's in the service's
  # namespace, and the manager's notify socket is gone there (sd_notify: ENOENT).
  grep -q " /run tmpfs " /proc/mounts || { mkdir -p /run && mount -t tmpfs -o mode=755 tmpfs /run && MOUNTED_RUN=1; }
  mkdir -p /run/systemd/system  # in the tmpfs above: gone with it
  grep -q " /sys/fs/cgroup cgroup2 " /proc/mounts || { mount -t cgroup2 none /sys/fs/cgroup && MOUNTED_CG=1; }
  # /root and /home (ProtectHome= hides them: they must exist), /dev/pts and /dev/shm
  # (PrivateDevices= binds them into the service's /dev)
  mkdir -p /root /home /dev/pts /dev/shm
  grep -q " /dev/pts devpts " /proc/mounts || mount -t devpts devpts /dev/pts
  grep -q " /dev/shm tmpfs " /proc/mounts || mount -t tmpfs tmpfs /dev/shm
  mkdir -p /etc
  [ -e /etc/passwd ] || MADE_PASSWD=1
  if [ "$XDG_RUNTIME_DIR" != /run ]; then
    rm -rf "$XDG_RUNTIME_DIR"
    mkdir -p "$XDG_RUNTIME_DIR"
    chmod 700 "$XDG_RUNTIME_DIR"
  fi
  mkdir -p "$XDG_RUNTIME_DIR/systemd/user"
}

mgr_start() {
  MGR_UNIT=$1
  # A watchdog kill is SIGABRT: no core file of a service in the guest's RAM.
  ulimit -c 0  # busybox ash and dash have -c
  # /dev/kmsg without its rate limit (10 lines per 5 s), for the manager's log.
  MGR_DEVKMSG=$(cat /proc/sys/kernel/printk_devkmsg)
  echo on >/proc/sys/kernel/printk_devkmsg
  _t=$(cut -d' ' -f1 /proc/uptime)
  "$MGR_SYSTEMD" --user --log-target=kmsg --log-level=info >manager.out 2>&1 &
  MGR_PID=$!
  _i=0
  until [ "$(sctl is-system-running 2>/dev/null)" = running ] || [ "$(sctl is-system-running 2>/dev/null)" = degraded ]; do
    _i=$((_i + 1))
    if [ $_i -ge 150 ] || ! kill -0 "$MGR_PID" 2>/dev/null; then echo "FAIL: the systemd user manager did not come up"; return 1; fi
    sleep 0.1
  done
  say "systemd $(sctl --version | head -n1 | cut -d' ' -f2) user manager up after $(fault_since "$_t") s ($(sctl is-system-running)), runtime folder $XDG_RUNTIME_DIR"
  # /run/systemd/inaccessible: the nodes PID 1 makes at boot for the sandboxing to mount
  # over hidden paths (a user manager makes its own in its runtime folder)
  if [ ! -e /run/systemd/inaccessible ]; then
    mkdir -p /run/systemd/inaccessible
    mount --bind "$XDG_RUNTIME_DIR/systemd/inaccessible" /run/systemd/inaccessible && MOUNTED_INACC=1
  fi
  # The service runs as its own user (User= of the unit) and must reach the manager's
  # notify socket, as it reaches a system manager's /run/systemd/notify (mode 0777). A user
  # manager's socket is its own user's (0755): opened up here, with the way to it.
  chmod 755 "$XDG_RUNTIME_DIR" "$XDG_RUNTIME_DIR/systemd"
  chmod 777 "$XDG_RUNTIME_DIR/systemd/notify"
  [ "$(prop LoadState)" = loaded ] || { echo "FAIL: $MGR_UNIT not loaded: $(prop LoadState) $(prop LoadError)"; return 1; }
  return 0
}

mgr_stop() {
  [ -n "$MGR_UNIT" ] && sctl stop "$MGR_UNIT" >/dev/null 2>&1
  if [ -n "$MGR_PID" ] && kill -0 "$MGR_PID" 2>/dev/null; then
    kill -TERM "$MGR_PID" 2>/dev/null
    wait "$MGR_PID" 2>/dev/null
    mlog
  fi
  MGR_UNIT=''
}

mgr_cleanup() {
  mgr_stop
  [ -n "$MGR_DEVKMSG" ] && echo "$MGR_DEVKMSG" >/proc/sys/kernel/printk_devkmsg
  [ "$XDG_RUNTIME_DIR" != /run ] && rm -rf "$XDG_RUNTIME_DIR"
  [ -n "$MOUNTED_INACC" ] && umount /run/systemd/inaccessible 2>/dev/null
  [ -n "$MOUNTED_CG" ] && umount /sys/fs/cgroup 2>/dev/null
  [ -n "$MOUNTED_RUN" ] && umount /run 2>/dev/null
  [ -n "$MADE_PASSWD" ] && rm -f /etc/passwd /etc/group /etc/shadow /etc/gshadow
  MGR_DEVKMSG='' MOUNTED_INACC='' MOUNTED_CG='' MOUNTED_RUN='' MADE_PASSWD=''
}

sctl() { systemctl --user "$@"; }
prop() { sctl show --value -p "$1" "$MGR_UNIT" 2>/dev/null; }
prop_us() {
  _v=$(sctl show --value --timestamp=us+utc -p "$1" "$MGR_UNIT" 2>/dev/null)  # "Mon 2026-12-14 01:07:52.123456 UTC"
  set -- $_v
  [ $# -ge 3 ] || { echo ""; return; }
  _s=$(date -u -d "$2 ${3%.*}" +%s 2>/dev/null) || { echo ""; return; }
  echo "$_s.${3#*.}"
}
wait_active() {
  _end=$(($(fault_now) + $2))
  while [ "$(fault_now)" -lt "$_end" ]; do
    [ "$(prop ActiveState)" = active ] && [ "$(prop NRestarts)" = "$1" ] && return 0
    sleep 0.2
  done
  return 1
}
wait_gone() {
  _end=$(($(fault_now) + $1))
  while [ "$(fault_now)" -lt "$_end" ]; do
    case "$(prop ActiveState)" in inactive|failed) return 0 ;; esac
    sleep 0.2
  done
  return 1
}
show_unit() {
  sctl show -p ActiveState -p SubState -p Result -p MainPID -p NRestarts -p ExecMainCode -p ExecMainStatus "$MGR_UNIT" |
    tr '\n' ' '
  echo
}
# The manager logs to the kernel's ring buffer (a user manager's "console" is
# /dev/console); mlog copies its lines to manager.log.
mlog() { dmesg | grep "systemd\[$MGR_PID\]" >manager.log; }
