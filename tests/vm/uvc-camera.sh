# shellcheck shell=bash
# Sourced by run-uvc.sh and run-libcamera.sh: starts nae-uvc-cam with the uvcvideo
# test's camera options (uvc_check.py camera-args) on a unix socket.
# start_camera CAM_EXE SOCKET LOG STDERR: sets cam_pid; fails (return 1) when the
# camera does not listen within 10 s.  An EXIT trap stops it if the caller dies.
start_camera() {
  local exe=$1 sock=$2 log=$3 err=$4
  local -a args
  read -r -a args < <(/usr/bin/python3 "$here/uvc_check.py" camera-args)
  echo "camera: nae-uvc-cam ${args[*]}"
  rm -f "$sock"
  "$exe" --socket "$sock" --log "$log" --accept-timeout 200 "${args[@]}" 2>"$err" &
  cam_pid=$!
  trap 'kill "$cam_pid" 2>/dev/null || true' EXIT
  for _ in $(seq 100); do
    [[ -S $sock ]] && break
    kill -0 "$cam_pid" 2>/dev/null || break
    sleep 0.1
  done
  [[ -S $sock ]] || { cat "$err"; echo "FAIL: nae-uvc-cam did not listen on $sock"; return 1; }
}

# stop_camera: after the guest; sets cam_rc.  The camera ends when the guest
# disconnects; one the guest never reached (no boot) is stopped after 5 s.
stop_camera() {
  for _ in $(seq 50); do
    kill -0 "$cam_pid" 2>/dev/null || break
    sleep 0.1
  done
  kill "$cam_pid" 2>/dev/null || true
  cam_rc=0
  wait "$cam_pid" || cam_rc=$?
  trap - EXIT
}

# usb_redir_args SOCKET: the QEMU arguments that put the camera on an EHCI bus
# (libcamera needs the controller's ACPI node; qemu-xhci refuses this peer).
usb_redir_args() {
  echo "-device usb-ehci,id=ehci -chardev socket,id=ur,path=$1 -device usb-redir,chardev=ur,bus=ehci.0"
}
