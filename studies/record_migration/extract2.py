import json, subprocess, sys, pathlib
REPO='/work/main'
src = subprocess.run(['git','-C',REPO,'show','d3776d2:bench/paper_screens.py'],capture_output=True,text=True).stdout
ns = {}
# Only the tables: VARIANTS and HISTORY.
code = src[src.index('VARIANTS = {'):src.index('RANDOM_START_RANGE')] + src[src.index('HISTORY = {'):src.index('def run(')]
exec(code, ns)
VARIANTS, HISTORY = ns['VARIANTS'], ns['HISTORY']
out = {}
for name in list(VARIANTS) + list(HISTORY):
  f = f'bench/results/paper_screens/{name}/episodes.jsonl'
  lines = pathlib.Path('/tmp/mig/orig', f).read_text().splitlines()
  if name in HISTORY:
    commit = HISTORY[name].split(':')[0]; extra = {}
  else:
    commit = 'd3776d2'; g, o = VARIANTS[name]; extra = {'guidance': g, **o}
  full = subprocess.run(['git','-C',REPO,'rev-parse',commit],capture_output=True,text=True).stdout.strip()
  wt = f'/tmp/wt/{full[:10]}'
  if not pathlib.Path(wt).exists():
    subprocess.run(['git','-C',REPO,'worktree','add','--detach',wt,full],capture_output=True,check=True)
  payload = ''.join(json.dumps({'task': json.loads(l)['task'], 'params': {**json.loads(l)['params'], **extra}})+'\n' for l in lines)
  res = subprocess.run([sys.executable,'/tmp/mig/old_settings.py',wt], input=payload, capture_output=True, text=True, cwd=wt, env={'PYTHONPATH':wt,'PATH':'/usr/bin:/bin','MUJOCO_GL':'egl','HOME':'/root'})
  assert res.returncode == 0, res.stderr[-1500:]
  rows = [json.loads(x) for x in res.stdout.splitlines()]
  assert not any('error' in r for r in rows), (name, rows[0])
  out[f] = {'commit': full, 'settings': rows}
  print(name, commit, len(rows), flush=True)
json.dump(out, open('/tmp/mig/screens_settings.json','w'))
