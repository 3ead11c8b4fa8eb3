// Decodes every event of an lcm-logger log with the tdm types jar, the way lcm-spy does
// (type found by the 8-byte fingerprint at the start of each message), and prints per
// channel how many events decoded as which type. Exit 1 if any event did not decode.
//   java -cp tdm_lcmtypes.jar:/usr/share/java/lcm.jar:. DecodeLog run.lcmlog
import java.io.ByteArrayInputStream;
import java.io.DataInputStream;
import java.util.HashMap;
import java.util.Map;
import java.util.TreeMap;
import java.util.jar.JarEntry;
import java.util.jar.JarFile;

public class DecodeLog {
  public static void main(String[] args) throws Exception {
    String jarPath = System.getProperty("tdm.jar");
    Map<Long, Class<?>> byFingerprint = new HashMap<>();
    try (JarFile jar = new JarFile(jarPath)) {
      for (JarEntry e : java.util.Collections.list(jar.entries())) {
        String name = e.getName();
        if (!name.startsWith("tdm/lcmt_") || !name.endsWith(".class") || name.contains("$")) continue;
        Class<?> c = Class.forName(name.replace('/', '.').replace(".class", ""));
        byFingerprint.put(c.getField("LCM_FINGERPRINT").getLong(null), c);
      }
    }
    lcm.logging.Log log = new lcm.logging.Log(args[0], "r");
    Map<String, Map<String, Integer>> counts = new TreeMap<>();
    int failures = 0;
    while (true) {
      lcm.logging.Log.Event ev;
      try {
        ev = log.readNext();
      } catch (java.io.EOFException eof) {
        break;
      }
      if (ev.channel.equals("LCM_SELF_TEST")) continue;  // LCM's own start-up probe, not ours
      long fingerprint = new DataInputStream(new ByteArrayInputStream(ev.data)).readLong();
      Class<?> c = byFingerprint.get(fingerprint);
      String type;
      if (c == null) {
        type = "UNKNOWN";
        failures++;
      } else {
        try {
          c.getConstructor(byte[].class).newInstance((Object) ev.data);
          type = c.getSimpleName();
        } catch (Exception ex) {
          type = c.getSimpleName() + " (decode failed: " + ex.getCause() + ")";
          failures++;
        }
      }
      counts.computeIfAbsent(ev.channel, k -> new TreeMap<>()).merge(type, 1, Integer::sum);
    }
    for (Map.Entry<String, Map<String, Integer>> e : counts.entrySet()) {
      System.out.println(e.getKey() + ": " + e.getValue());
    }
    System.out.println(failures == 0 ? "every event decoded" : failures + " events did not decode");
    System.exit(failures == 0 ? 0 : 1);
  }
}
