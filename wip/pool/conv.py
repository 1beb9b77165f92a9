import re, sys, textwrap

def split_top(s, sep=','):
    out=[];depth=0;cur='';i=0;instr=False
    while i < len(s):
        c=s[i]
        if instr:
            cur+=c
            if c=='\\': cur+=s[i+1]; i+=2; continue
            if c=='"': instr=False
        elif c=='"': instr=True; cur+=c
        elif c in '([{<': depth+=1; cur+=c
        elif c in ')]}>' : depth-=1; cur+=c
        elif c==sep and depth==0: out.append(cur); cur=''
        else: cur+=c
        i+=1
    if cur.strip(): out.append(cur)
    return [x.strip() for x in out if x.strip()]

def find_block(s, start):
    # s[start] == '{' ; return index after matching '}'
    depth=0;i=start;instr=False
    while True:
        c=s[i]
        if instr:
            if c=='\\': i+=2; continue
            if c=='"': instr=False
        elif c=='"': instr=True
        elif c=='{': depth+=1
        elif c=='}':
            depth-=1
            if depth==0: return i+1
        i+=1

def unrust(lit):
    # concatenated rust string literal content -> text
    parts=re.findall(r'"((?:[^"\\]|\\.)*)"', lit, re.S)
    t=''.join(parts)
    t=re.sub(r'\\\n\s*','',t)
    t=t.replace('\\"','"').replace('\\\\','\\')
    return t

def parse_docs(body):
    m=re.search(r'const DOCS: &\'static \[\(&\'static str, &\'static str\)\] =\s*&\[(.*?)\];\n', body, re.S)
    if not m: return None, body
    inner=m.group(1)
    docs={}
    for t in re.finditer(r'\(\s*"(\w+)",\s*((?:"(?:[^"\\]|\\.)*"\s*)+),?\s*\)', inner, re.S):
        docs[t.group(1)]=unrust(t.group(2))
    body=body[:m.start()]+body[m.end():]
    return docs, body

def docline(text, indent):
    t=text.strip()
    w=textwrap.wrap(t, width=116-len(indent)-4, break_on_hyphens=False, break_long_words=False)
    return ''.join(f'{indent}/// {l}\n' for l in w)

def convert(path, name, macro='alfd_framework::params!', usedocs='docs'):
    s=open(path).read()
    # struct
    m=re.search(r'((?:[ \t]*///[^\n]*\n)*)#\[derive\(([^)]*)\)\]\n#\[serde\(default, deny_unknown_fields\)\]\npub struct '+name+r' \{', s)
    if not m: raise SystemExit(f'{path}: struct {name} not found')
    sdoc=m.group(1); derives=[d.strip() for d in m.group(2).split(',')]
    bstart=m.end()-1; bend=find_block(s,bstart)
    fields_src=s[bstart+1:bend-1]
    fields=[]; cur_doc=[]
    for line in fields_src.split('\n'):
        l=line.strip()
        if not l: continue
        if l.startswith('///'): cur_doc.append(l[3:].strip()); continue
        if l.startswith('#['): raise SystemExit(f'{path}: field attr {l}')
        fm=re.match(r'pub (\w+): (.*),$', l)
        if not fm: raise SystemExit(f'{path}: field line {l!r}')
        fields.append((fm.group(1), fm.group(2), ' '.join(cur_doc))); cur_doc=[]
    has_default_derive='Default' in derives
    derives=[d for d in derives if d not in ('Serialize','Deserialize','Default','serde::Serialize','serde::Deserialize')]
    # default impl
    defaults={}
    dm=re.search(r'impl Default for '+name+r' \{\n    fn default\(\) -> Self \{\n\s*Self \{', s)
    drange=None
    if dm:
        b=dm.end()-1; e=find_block(s,b)
        for kv in split_top(s[b+1:e-1]):
            k,v=kv.split(':',1) if ':' in kv else (kv,kv)
            defaults[k.strip()]=v.strip()
        # the impl ends at "}\n}\n" after e
        tail=re.match(r'\s*\}\n\}\n', s[e:])
        if not tail: raise SystemExit(f'{path}: default impl tail')
        drange=(dm.start(), e+tail.end())
    elif not has_default_derive:
        raise SystemExit(f'{path}: no Default for {name}')
    # params impl
    pm=re.search(r'impl Params for '+name+r' \{', s)
    pb=pm.end()-1; pe=find_block(s,pb)
    body=s[pb+1:pe-1]
    docs,body=parse_docs(body)
    body=re.sub(r'^\s*\n','',body).rstrip()
    if body.strip(): pimpl=f'impl Params for {name} {{\n{body}\n}}'
    else: pimpl=f'impl Params for {name} {{}}'
    # build macro text
    out=f'{macro} {{\n'
    out+=''.join('    '+l.strip()+'\n' for l in sdoc.strip('\n').split('\n')) if sdoc.strip() else ''
    out+=f'    #[derive({", ".join(derives)})]\n    pub struct {name} {{\n'
    for (f,t,fd) in fields:
        d=(docs or {}).get(f) if usedocs=='docs' else None
        if not d: d=fd
        out+=docline(d,'        ')
        zero={'u32':'0','usize':'0','u64':'0','bool':'false','f64':'0.0'}
        dv=defaults.get(f, zero.get(t,'Default::default()'))
        if f in defaults and defaults[f]==f: raise SystemExit(f'{path}: shorthand default {f}')
        out+=f'        pub {f}: {t} = {dv},\n'
    out+='    }\n}\n'
    # splice: replace struct..., remove default impl, replace params impl
    pieces=[(m.start(), bend, out), (pm.start(), pe, pimpl)]
    if drange: pieces.append((drange[0], drange[1], ''))
    pieces.sort(reverse=True)
    for a,b,t in pieces:
        s=s[:a]+t+s[b:]
    s=re.sub(r'\n\n\n+','\n\n',s)
    open(path,'w').write(s)
    print('ok',path,name)

if __name__=='__main__':
    convert(sys.argv[1], sys.argv[2], *(sys.argv[3:]))
