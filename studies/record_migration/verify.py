import collections, json, pathlib, sys, time
from debris_suite.evaluation import reproduce, results
root = pathlib.Path('/tmp/mig/out')
files = sorted(root.glob('**/episodes.jsonl'))
chosen = []
for f in files:
  records = results.read_jsonl(f)
  caps = reproduce.sample(records, captures=1, failures=0)
  fails = [r for r in records if not r['metrics'].get('captured')][:1]
  for r in caps + fails:
    chosen.append((str(f.relative_to(root)), r))
print(len(chosen), 'episodes', flush=True)
by_id = {r['id']: f for f, r in chosen}
t0 = time.time()
done = {json.loads(l)['id'] for l in open('/tmp/mig/verify.jsonl')} if pathlib.Path('/tmp/mig/verify.jsonl').stat().st_size else set()
todo = [r for f, r in chosen if r['id'] not in done]
todo.sort(key=lambda r: not r['metrics'].get('captured'))
part, parts = int(sys.argv[1]), int(sys.argv[2])
todo = todo[part::parts]
out = open(f'/tmp/mig/verify{part}.jsonl', 'a')
for rerun in reproduce.rerun(todo, nsim=16, nthread=1):
  out.write(json.dumps({'id': rerun.record['id'], 'file': by_id[rerun.record['id']], 'identical': rerun.identical, 'difference': rerun.difference()}) + '\n'); out.flush()
print('done', time.time() - t0)
