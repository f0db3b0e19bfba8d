"""Phase 1: for each committed record, the settings under the code of its commit's parent and of its commit."""
import collections, json, pathlib, subprocess, sys
REPO = '/work/main'; REV = 'd3776d2'
def git(*a): return subprocess.run(('git','-C',REPO)+a, capture_output=True, text=True, check=True).stdout
files = [f for f in git('ls-tree','-r','--name-only',REV,'bench/results').split() if f.endswith('episodes.jsonl')]
lines_by = {}
need = collections.defaultdict(list)  # code commit -> [(file, lineno)]
for f in files:
  text = git('show', f'{REV}:{f}').splitlines()
  blame = [l.split()[0] for l in git('blame','-s','-l','-C','-C',REV,'--',f).splitlines()]
  assert len(blame) == len(text), f
  lines_by[f] = (text, blame)
  for i,(line,c) in enumerate(zip(text, blame)):
    parent = git('rev-parse', f'{c}^').strip()
    need[parent].append((f,i)); need[c].append((f,i))
out = collections.defaultdict(dict)
for k,(items) in need.items():
  wt = f'/tmp/wt/{k[:10]}'
  if not pathlib.Path(wt).exists():
    subprocess.run(['git','-C',REPO,'worktree','add','--detach',wt,k],capture_output=True,check=True)
  payload = '\n'.join(json.dumps({'task': json.loads(lines_by[f][0][i])['task'], 'params': json.loads(lines_by[f][0][i])['params']}) for f,i in items)+'\n'
  res = subprocess.run([sys.executable,'/tmp/mig/old_settings.py',wt], input=payload, capture_output=True, text=True, cwd=wt, env={'PYTHONPATH':wt,'PATH':'/usr/bin:/bin','MUJOCO_GL':'egl','HOME':'/root'})
  if res.returncode: print('FAIL', k, res.stderr[-2000:]); continue
  for (f,i),line in zip(items, res.stdout.splitlines()):
    out[(f,i)][k] = json.loads(line)
  print(k[:10], len(items), flush=True)
result = {}
for f,(text,blame) in lines_by.items():
  rows=[]
  for i,c in enumerate(blame):
    parent = git('rev-parse', f'{c}^').strip()
    rows.append({'commit': c, 'parent': parent, 'at_parent': out[(f,i)].get(parent), 'at_commit': out[(f,i)].get(c)})
  result[f]=rows
json.dump(result, open('/tmp/mig/old_settings.json','w'))
print('done')
