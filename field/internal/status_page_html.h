// The status page: one self-contained HTML document (no external resources:
// mine networks have no internet). Its script fetches /status.json every
// 250 ms and redraws. Element ids the tests read: banner, pose-x, pose-y,
// pose-heading, pose-status, pose-seq, plan (the SVG), channels, alarms.
#ifndef WIREPOSE_FIELD_INTERNAL_STATUS_PAGE_HTML_H_
#define WIREPOSE_FIELD_INTERNAL_STATUS_PAGE_HTML_H_

namespace wirepose {
namespace field {
namespace internal {

inline const char* StatusPageHtmlText() {
  return R"HTML(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>wireposed</title>
<style>
body{font-family:sans-serif;margin:8px;background:#f4f4f4;color:#111}
#banner{padding:6px 10px;font-weight:bold;font-size:20px;border-radius:4px;background:#888;color:#fff}
#banner.ok{background:#2a7a2a}#banner.excluded{background:#b07a00}#banner.alarm,#banner.invalid{background:#b00020}
#banner.stale,#banner.starting{background:#555}
.row{display:flex;gap:12px;margin-top:8px;flex-wrap:wrap}
.box{background:#fff;border:1px solid #ccc;border-radius:4px;padding:6px}
table{border-collapse:collapse;font-size:13px}td,th{border-bottom:1px solid #ddd;padding:2px 6px;text-align:right}
th{text-align:left}td.l{text-align:left}
#alarms{font-size:13px;max-height:260px;overflow:auto;margin:0;padding-left:18px}
.num{font-family:monospace;font-size:15px}
svg text{font-family:sans-serif}
</style></head><body>
<div id="banner" class="starting">wireposed: waiting for data</div>
<div class="row">
<div class="box"><svg id="plan" width="620" height="460" viewBox="0 0 620 460"></svg></div>
<div class="box">
<table>
<tr><th>status</th><td id="pose-status" class="l">-</td></tr>
<tr><th>x</th><td class="num" id="pose-x">-</td></tr>
<tr><th>y</th><td class="num" id="pose-y">-</td></tr>
<tr><th>heading (deg)</th><td class="num" id="pose-heading">-</td></tr>
<tr><th>sigma x / y</th><td class="num" id="pose-sigma">-</td></tr>
<tr><th>sigma heading (deg)</th><td class="num" id="pose-sigma-h">-</td></tr>
<tr><th>protection level</th><td class="num" id="pose-hpl">-</td></tr>
<tr><th>heading PL (deg)</th><td class="num" id="pose-hpl-h">-</td></tr>
<tr><th>z / roll / pitch (deg)</th><td class="num" id="pose-att">-</td></tr>
<tr><th>sigma z / roll / pitch</th><td class="num" id="pose-att-sigma">-</td></tr>
<tr><th>attitude</th><td id="pose-att-src" class="l">-</td></tr>
<tr><th>sample</th><td class="num" id="pose-seq">-</td></tr>
<tr><th>input</th><td id="input" class="l">-</td></tr>
<tr><th>latency p50 / p99</th><td class="num" id="latency">-</td></tr>
</table>
<svg id="zoom" width="220" height="220" viewBox="0 0 220 220"></svg>
<div id="zoom-label" style="font-size:12px"></div>
</div></div>
<div class="row">
<div class="box"><b>input channels</b>
<table id="channels"><tr><th>cable</th><th>A/D</th><th>raw</th><th>reading</th><th>used</th><th>reason</th><th>residual</th></tr></table></div>
<div class="box" style="min-width:360px"><b>last alarms and events</b><ol id="alarms"></ol></div>
<div class="box"><b>outputs</b><pre id="outputs" style="font-size:12px;margin:0"></pre></div>
</div>
<script>
"use strict";
function f(v,d){return (v===null||v===undefined)?"-":Number(v).toFixed(d);}
function esc(s){return String(s).replace(/[&<>"]/g,function(c){return {"&":"&amp;","<":"&lt;",">":"&gt;","\"":"&quot;"}[c];});}
function setText(id,t){document.getElementById(id).textContent=t;}
// Machine-frame point -> local frame at pose p (heading in degrees).
function toLocal(p,x,y){var h=p.heading_deg*Math.PI/180,c=Math.cos(h),s=Math.sin(h);return [p.x+c*x-s*y,p.y+s*x+c*y];}
// 95 pct ellipse of a 2 x 2 covariance: semi-axes and angle (radians).
function ellipse(c){var a=c[0][0],b=c[0][1],d=c[1][1];if(a===null||d===null)return null;
var m=(a+d)/2,r=Math.sqrt(Math.max(0,(a-d)*(a-d)/4+b*b));var k=Math.sqrt(5.991);
return {ra:k*Math.sqrt(Math.max(0,m+r)),rb:k*Math.sqrt(Math.max(0,m-r)),ang:0.5*Math.atan2(2*b,a-d)};}
function cableColor(ch){if(ch.used)return "#1a8a1a";
var r=ch.reason||"";if(ch.health!=="ok"||r==="missing"||r==="")return "#999";return "#d01010";}
function draw(s){
var L=s.layout,p=s.pose,svg=document.getElementById("plan");
var cur=p&&p.current&&p.valid;
var pts=[];L.anchors.forEach(function(a){pts.push([a.x,a.y]);});
var pose=(p&&p.valid)?p:null;
var outline=[],att={};
if(pose){L.outline.forEach(function(q){outline.push(toLocal(pose,q[0],q[1]));});
L.attachments.forEach(function(a){att[a.id]=toLocal(pose,a.x,a.y);});
outline.forEach(function(q){pts.push(q);});}
var minx=1e9,maxx=-1e9,miny=1e9,maxy=-1e9;pts.forEach(function(q){minx=Math.min(minx,q[0]);maxx=Math.max(maxx,q[0]);miny=Math.min(miny,q[1]);maxy=Math.max(maxy,q[1]);});
var w=Math.max(maxx-minx,1),h=Math.max(maxy-miny,1);var sc=Math.min(560/w,400/h);
function X(x){return 30+(x-minx)*sc+(560-w*sc)/2;}function Y(y){return 430-(y-miny)*sc-(400-h*sc)/2;}
var o=[];
o.push('<rect x="0" y="0" width="620" height="460" fill="#fbfbf8"/>');
if(pose){var poly=outline.map(function(q){return X(q[0]).toFixed(1)+","+Y(q[1]).toFixed(1);}).join(" ");
o.push('<polygon id="machine" points="'+poly+'" fill="'+(cur?"#cfe0f5":"#ddd")+'" stroke="'+(cur?"#2050a0":"#888")+'" stroke-width="2"'+(cur?"":' stroke-dasharray="6,4"')+'/>');}
var chById={};(s.channels||[]).forEach(function(c){chById[c.id]=c;});
if(pose){L.transducers.forEach(function(t){var a=L.anchors.filter(function(q){return q.id===t.anchor;})[0];var b=att[t.attachment];if(!a||!b)return;
var ch=chById[t.id]||{used:false,health:"no_data"};var col=cur?cableColor(ch):"#aaa";var dash=(ch.used||!cur)?"":' stroke-dasharray="5,4"';
o.push('<line class="cable" data-id="'+esc(t.id)+'" x1="'+X(a.x).toFixed(1)+'" y1="'+Y(a.y).toFixed(1)+'" x2="'+X(b[0]).toFixed(1)+'" y2="'+Y(b[1]).toFixed(1)+'" stroke="'+col+'" stroke-width="2.5"'+dash+'/>');
o.push('<text x="'+((X(a.x)+X(b[0]))/2+4).toFixed(1)+'" y="'+((Y(a.y)+Y(b[1]))/2-4).toFixed(1)+'" font-size="12" fill="'+col+'">'+esc(t.id)+'</text>');});
L.attachments.forEach(function(a){var b=att[a.id];o.push('<circle cx="'+X(b[0]).toFixed(1)+'" cy="'+Y(b[1]).toFixed(1)+'" r="4" fill="#2050a0"/>');});
var e=pose.cov_xy?ellipse(pose.cov_xy):null;var cx=X(pose.x),cy=Y(pose.y);
if(e)o.push('<ellipse id="ellipse" cx="'+cx.toFixed(1)+'" cy="'+cy.toFixed(1)+'" rx="'+Math.max(e.ra*sc,0.5).toFixed(2)+'" ry="'+Math.max(e.rb*sc,0.5).toFixed(2)+'" transform="rotate('+(-e.ang*180/Math.PI).toFixed(2)+' '+cx.toFixed(1)+' '+cy.toFixed(1)+')" fill="none" stroke="#c06000" stroke-width="1.5"/>');
if(pose.hpl!==null)o.push('<circle id="hpl" cx="'+cx.toFixed(1)+'" cy="'+cy.toFixed(1)+'" r="'+Math.max(pose.hpl*sc,1).toFixed(2)+'" fill="none" stroke="#b00020" stroke-dasharray="3,3"/>');
o.push('<path d="M'+(cx-6)+' '+cy+'h12M'+cx+' '+(cy-6)+'v12" stroke="#000"/>');}
L.anchors.forEach(function(a){o.push('<rect x="'+(X(a.x)-5).toFixed(1)+'" y="'+(Y(a.y)-5).toFixed(1)+'" width="10" height="10" fill="#333"/><text x="'+(X(a.x)-8).toFixed(1)+'" y="'+(Y(a.y)+18).toFixed(1)+'" font-size="12">'+esc(a.id)+'</text>');});
var bar=Math.pow(10,Math.floor(Math.log10(w/4)));o.push('<path d="M20 450h'+(bar*sc).toFixed(1)+'" stroke="#000" stroke-width="2"/><text x="22" y="444" font-size="11">'+bar+' '+esc(L.units)+'</text>');
if(!cur)o.push('<text x="310" y="40" font-size="28" text-anchor="middle" fill="#b00020">'+(p?"STALE: NOT CURRENT":"NO POSE")+'</text>');
svg.innerHTML=o.join("");
// Inset: the ellipse and the protection level, magnified.
var z=document.getElementById("zoom"),zo=['<rect x="0" y="0" width="220" height="220" fill="#fff"/>'];
if(pose){var e2=pose.cov_xy?ellipse(pose.cov_xy):null;var span=Math.max(pose.hpl||0,e2?e2.ra:0,1e-6);var zs=90/span;
if(e2)zo.push('<ellipse cx="110" cy="110" rx="'+(e2.ra*zs).toFixed(2)+'" ry="'+(e2.rb*zs).toFixed(2)+'" transform="rotate('+(-e2.ang*180/Math.PI).toFixed(2)+' 110 110)" fill="#fde8d0" stroke="#c06000"/>');
if(pose.hpl!==null)zo.push('<circle cx="110" cy="110" r="'+(pose.hpl*zs).toFixed(2)+'" fill="none" stroke="#b00020" stroke-dasharray="4,3"/>');
zo.push('<path d="M104 110h12M110 104v12" stroke="#000"/>');
document.getElementById("zoom-label").textContent="inset: 95% ellipse (orange), protection level (red); radius "+span.toPrecision(3)+" "+L.units;}
z.innerHTML=zo.join("");}
function render(s){
var p=s.pose,b=document.getElementById("banner");var st=s.input.state;
var cls=st==="ok"&&p?p.status:st;b.className=cls;
b.textContent=(st==="stale"?"STALE: no input for "+(s.input.age_ms/1000).toFixed(1)+" s":st==="starting"?"starting: no sample yet":"pose "+p.status)+" - "+s.layout.name;
setText("pose-status",p?(p.status+(p.current?"":" (stale)")+(p.message?": "+p.message:"")):"-");
setText("pose-x",p?f(p.x,3):"-");setText("pose-y",p?f(p.y,3):"-");setText("pose-heading",p?f(p.heading_deg,2):"-");
setText("pose-sigma",p?f(p.sigma_x,3)+" / "+f(p.sigma_y,3):"-");setText("pose-sigma-h",p?f(p.sigma_heading_deg,3):"-");
setText("pose-hpl",p?f(p.hpl,3):"-");setText("pose-hpl-h",p?f(p.heading_pl_deg,2):"-");setText("pose-seq",p?String(p.seq):"-");
var att=p&&("attitude" in p);
setText("pose-att",att?f(p.z,3)+" / "+f(p.roll_deg,2)+" / "+f(p.pitch_deg,2):"planar (not modelled)");
setText("pose-att-sigma",att?f(p.sigma_z,3)+" / "+f(p.sigma_roll_deg,2)+" / "+f(p.sigma_pitch_deg,2):"-");
setText("pose-att-src",att?(p.attitude===null?"-":p.attitude+(p.attitude_reason?": "+p.attitude_reason:"")):"planar");
setText("input",s.input.type+" "+s.input.source+": "+st+(s.input.age_ms!==null?" (age "+s.input.age_ms+" ms)":"")+(s.input.failures>0?", "+s.input.failures+" failures: "+s.input.last_error:""));
setText("latency",f(s.latency_us.p50,0)+" / "+f(s.latency_us.p99,0)+" us");
var rows=['<tr><th>cable</th><th>A/D</th><th>raw</th><th>reading</th><th>used</th><th>reason</th><th>residual</th></tr>'];
s.channels.forEach(function(c){rows.push('<tr class="channel"><td class="l">'+esc(c.id)+'</td><td class="l">'+esc(c.health)+'</td><td>'+f(c.raw,0)+'</td><td>'+f(c.reading,4)+'</td><td>'+(c.used?"yes":"no")+'</td><td class="l">'+esc(c.reason||"")+'</td><td>'+f(c.residual,4)+'</td></tr>');});
(s.inclinometer||[]).forEach(function(a){rows.push('<tr class="inclinometer"><td class="l">'+esc(a.axis)+'</td><td class="l">'+esc(a.health)+'</td><td>'+f(a.raw,0)+'</td><td>'+f(a.reading,2)+'</td><td>'+(p&&p.attitude==="inclinometer"?"yes":"no")+'</td><td class="l"></td><td></td></tr>');});
document.getElementById("channels").innerHTML=rows.join("");
document.getElementById("alarms").innerHTML=s.alarms.map(function(a){var d=new Date(a.t*1000);return '<li>'+d.toISOString().substr(11,12)+' '+esc(a.text)+'</li>';}).join("");
setText("outputs",JSON.stringify(s.outputs,null,1));
draw(s);}
function poll(){fetch("/status.json",{cache:"no-store"}).then(function(r){return r.json();}).then(function(s){render(s);setTimeout(poll,250);})
.catch(function(e){var b=document.getElementById("banner");b.className="stale";b.textContent="wireposed not answering: "+e;setTimeout(poll,1000);});}
poll();
</script></body></html>
)HTML";
}

}  // namespace internal
}  // namespace field
}  // namespace wirepose

#endif  // WIREPOSE_FIELD_INTERNAL_STATUS_PAGE_HTML_H_
