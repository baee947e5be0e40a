#!/usr/bin/env bash
# A one-node Slurm cluster on this machine (Debian's slurm-wlm and munge, as root), then the
# shipped Slurm scripts submitted to it from this checkout exactly as the README tells a user:
# the shard array and its dependent merge of tests/data/ci_campaign.toml. The merged report
# must equal a single `sweep` of the same file byte for byte (campaign JSON, trials CSV).
#
# Usage: .ci/slurm_cluster.sh OUT_DIR   (OUT_DIR holds the single sweep's results)
# Fails, saying why, when the cluster cannot be started or a job does not finish.
set -euo pipefail
cd "$(dirname "$0")/.."
single="$1"
started=$SECONDS
say() { echo "slurm: $*"; }
fail() { echo "slurm: $*" >&2; exit 1; }

if ! command -v slurmctld >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
  say "installing slurmctld, slurmd, slurm-client and munge from Debian's packages"
  apt-get update -qq >/dev/null || fail "apt-get update failed: Debian's packages are not reachable"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    slurmctld slurmd slurm-client munge >/dev/null || fail "installing slurm-wlm and munge failed"
fi

# munge: a fresh key owned by munge, the daemon started as the munge user.
install -d -o munge -g munge -m 0700 /etc/munge /var/lib/munge /var/log/munge
install -d -o munge -g munge -m 0755 /run/munge
if [ ! -s /etc/munge/munge.key ]; then
  dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none
fi
chown munge:munge /etc/munge/munge.key
chmod 400 /etc/munge/munge.key
pgrep -x munged >/dev/null || su -s /bin/sh munge -c /usr/sbin/munged \
  || fail "munged did not start"
munge -n | unmunge >/dev/null || fail "munge cannot encode and decode a credential"

host=$(hostname -s)
cpus=$(nproc)
mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
cat > /etc/slurm/slurm.conf <<EOF
ClusterName=ci
SlurmctldHost=$host
AuthType=auth/munge
CredType=cred/munge
SlurmUser=root
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
pgrep -x slurmctld >/dev/null || slurmctld || fail "slurmctld did not start (/var/log/slurm/slurmctld.log)"
pgrep -x slurmd >/dev/null || slurmd || fail "slurmd did not start (/var/log/slurm/slurmd.log)"
for _ in $(seq 1 30); do
  state=$(sinfo -h -n "$host" -o %T 2>/dev/null || true)
  [ "$state" = idle ] && break
  sleep 1
done
[ "$state" = idle ] || fail "the node is '$state', not idle, 30 s after starting (sinfo: $(sinfo 2>&1 | tr '\n' ' '))"
say "one-node cluster up ($host, $cpus CPUs) in $((SECONDS - started)) s"

# The shipped scripts, from this checkout, with a binary that is not on PATH: the
# repository's own release build, as a fresh clone has it after `cargo build --release`.
results="$single/slurm-results"
submitted=$(EXPERIMENT=tests/data/ci_campaign.toml RESULTS="$results" \
  scripts/slurm_submit.sh --array=1-4 --cpus-per-task=1) || fail "submission failed"
echo "$submitted"
array=$(echo "$submitted" | sed -n 's/^array job \([0-9]*\).*/\1/p')
merge=$(echo "$submitted" | sed -n 's/.*merge job \([0-9]*\).*/\1/p')
[ -n "$array" ] && [ -n "$merge" ] || fail "could not read the job ids from: $submitted"
logs() {
  for log in shards/*-"$array"_*.log shards/*-"$merge".log; do
    if [ -f "$log" ]; then echo "--- $log"; cat "$log"; fi
  done
}
for _ in $(seq 1 600); do
  [ -z "$(squeue -h -j "$array,$merge" 2>/dev/null)" ] && break
  if [ "$(squeue -h -j "$merge" -o %r 2>/dev/null)" = DependencyNeverSatisfied ]; then
    logs; scancel "$merge"; fail "an array task failed, so the merge (afterok) never runs"
  fi
  sleep 1
done
[ -z "$(squeue -h -j "$array,$merge" 2>/dev/null)" ] || { logs; fail "jobs $array and $merge still queued or running after 600 s"; }
logs
name=ci_campaign
for f in "$name.campaign.json" "$name.trials.csv"; do
  [ -s "$results/$f" ] || fail "the merge job left no $results/$f"
done
# The campaign report carries no wall-clock timing (its times are simulated: settling,
# saturation, divergence), so both files are compared byte for byte.
cmp "$single/$name.campaign.json" "$results/$name.campaign.json" \
  || fail "the merged campaign report differs from the single sweep"
cmp "$single/$name.trials.csv" "$results/$name.trials.csv" \
  || fail "the merged trials table differs from the single sweep"
say "4 shards and the dependent merge reproduce the single sweep (campaign JSON, trials CSV)"
say "cluster check took $((SECONDS - started)) s"
rm -rf "shards/$array" shards/*-"$array"_*.log shards/*-"$merge".log
rmdir shards 2>/dev/null || true
